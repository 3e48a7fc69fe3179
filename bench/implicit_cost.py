"""Cost of the implicit integrators at h = 1/60: Newton and CG iterations, capped solves and
frames per second for the 64 x 64, 1 m, 0.15 kg/m^2 cloth pinned at two corners, and for
hair (strands x 32 particles) hanging over a head sphere, with the automatic (band) and
the Jacobi preconditioner.

    python bench/implicit_cost.py [--strands 1000] [--no-write]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402
from hairsim.scene.assemble import assemble  # noqa: E402
from hairsim.collide import Sphere  # noqa: E402
from hairsim.integrators import BaraffWitkin, ImplicitEuler, Selle  # noqa: E402
from hairsim.mesh import build_cloth, build_hair, validate  # noqa: E402
from hairsim.mesh.generators import cloth_grid, helix_strands  # noqa: E402

H = 1 / 60


def cloth():
    n = 64
    top = cloth_grid(n, n, 1.0, 1.0)
    top.points[:, 2] = top.points[:, 1]
    top.points[:, 1] = 0.0
    body = build_cloth(validate(top), density=0.15, stretch_stiffness=2000.0, bending_stiffness=1e-5, damping=2.5e-5)
    body.nailed = np.array([n * (n - 1), n * n - 1])
    return assemble([body]), body.springs["stretch"]


def hair(strands):
    g = int(np.ceil(np.sqrt(strands)))
    roots = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, g), np.linspace(-0.2, 0.2, g)), -1).reshape(-1, 2)[:strands]
    roots = np.concatenate([roots, np.zeros((strands, 1))], 1)
    body = build_hair(validate(helix_strands(roots, length=0.3, segments=31, radius=0.01)), density=1e-3,
                      stretch_stiffness=50.0, bending_stiffness=1e-5, twist_stiffness=1e-5, damping=1e-6)
    head = Sphere(center=(0.0, 0.0, -0.12), radius=0.1, friction=0.2)  # under the roots: the strands drape on it
    return assemble([body], drag=1e-4, colliders=[head]), body.springs["stretch"]


def measure(label, make, frames=10, repeats=3):
    """Per-frame cost of each implicit integrator and preconditioner, one step per frame.
    Repetitions are interleaved across the configurations; the median is reported."""
    configs = [(cls, pre) for cls in (ImplicitEuler, BaraffWitkin, Selle) for pre in ("auto", "jacobi")]
    runs = {}
    for cls, pre in configs:
        asm, springs = make()
        integ = cls(1e-4, 200, pre)
        asm.system.advance(H, H, integ)  # warm-up: kernels loaded, ordering built
        runs[(cls.name, pre)] = (asm, springs, integ, [], [], [], [])
    for _ in range(repeats):
        for key, (asm, springs, integ, walls, its, newton, capped) in runs.items():
            t = time.perf_counter()
            for _ in range(frames):
                asm.system.advance(H, H, integ)
                its.append(int(asm.system.stats[0]))
                newton.append(int(asm.system.stats[3]))
                capped.append(int(asm.system.stats[2]))
            walls.append((time.perf_counter() - t) / frames)
    rows = []
    for (name, pre), (asm, springs, integ, walls, its, newton, capped) in runs.items():
        wall = statistics.median(walls)
        used = "band" if asm.system.last_params.plan.use_band else "jacobi"
        strain = np.abs(springs.strain(asm.system.state.x))
        rows.append([label, name, f"{pre} ({used})", f"{np.mean(newton):.1f}", f"{np.mean(its):.0f}",
                     f"{sum(capped)}", f"{1000 * wall:.1f}", f"{1 / wall:.1f}", f"{strain.mean():.2e}",
                     "yes" if np.all(np.isfinite(asm.system.state.x)) else "no"])
        print(rows[-1], flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--strands", type=int, default=1000)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    rows = (measure("cloth 64x64", cloth, args.frames)
            + measure(f"hair {args.strands} x 32", lambda: hair(args.strands), args.frames))
    body = "\n\n".join([
        "## Implicit integrators at h = 1/60 (one step per frame)",
        f"Machine: {machine()}. Command: `python bench/implicit_cost.py`. Median of 3 interleaved repetitions "
        f"of {args.frames} frames after one warm-up frame; tolerance 1e-4 (implicit_euler: Newton residual, "
        "at most 20 iterations; baraff_witkin and selle: CG residual), CG cap 200 per solve (selle makes two "
        "solves per step). Targets (issue 15): 60 frames/s for the cloth solved to tolerance (0 capped "
        "solves), 30 for the hair on a head sphere.",
        markdown_table(["system", "integrator", "preconditioner (used)", "Newton iterations per step",
                        "CG iterations per step", "capped solves", "ms per frame", "frames/s", "mean edge strain",
                        "finite"], rows),
        "Hair: the block-banded Cholesky preconditioner (`hairsim/linalg/band.py`) is the exact inverse "
        "for strands, so each solve takes one CG iteration (assembly, factor, solve and products run strand "
        "chunk by strand chunk in parallel); with Jacobi the cap ends every solve. Cloth: the coupling graph of a "
        "64 x 64 grid does not fit a narrow band, `auto` keeps Jacobi and the cap of 200 iterations bounds the "
        "cost (memory-bound matrix-free products on one thread)."])
    publish("implicit", body, not args.no_write)


if __name__ == "__main__":
    main()
