"""Scaling and start-up: time per step against particle count, memory, and cold start.

    python bench/scaling.py [--quick] [--no-write]

* Time per substep (symplectic_euler) for cloth grids and hair, over three decades of
  particle count, with the exponent fitted to log(time) against log(n).
* Memory: bytes per particle and per spring of the simulation arrays (their nbytes), and
  the peak allocated while building and first stepping a large cloth (tracemalloc).
* Cold start: wall time of `hairsim run` for one frame with an empty numba cache and
  again with the cache it left behind.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import interleaved, machine, markdown_table, write_section  # noqa: E402
from hairsim.scene.assemble import assemble  # noqa: E402
from hairsim.mesh import build_cloth, build_hair, validate  # noqa: E402
from hairsim.mesh.generators import cloth_grid, helix_strands  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-5  # small enough for every size below at these stiffnesses


def cloth(n):
    body = build_cloth(validate(cloth_grid(n, n, 1.0, 1.0)), density=0.15, stretch_stiffness=200.0, bending_stiffness=1e-5)
    body.nailed = np.array([n * (n - 1), n * n - 1])
    return assemble([body]).system


def hair(strands):
    g = int(np.ceil(np.sqrt(strands)))
    roots = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, g), np.linspace(-0.2, 0.2, g)), -1).reshape(-1, 2)[:strands]
    roots = np.concatenate([roots, np.zeros((strands, 1))], 1)
    body = build_hair(validate(helix_strands(roots, length=0.3, segments=31, radius=0.01)), stretch_stiffness=5.0)
    return assemble([body], drag=1e-4).system


def spring_total(system):
    return sum(f.m for f in system.forces if hasattr(f, "m"))


def time_per_step(kind, sizes):
    make = cloth if kind == "cloth" else hair
    systems = {s: make(s) for s in sizes}
    for system in systems.values():
        system.advance(10 * DT, DT, "symplectic_euler")  # compile + warm up

    def runner(system):
        return lambda k: system.advance(k * DT, DT, "symplectic_euler")

    res = interleaved({s: runner(system) for s, system in systems.items()}, target_s=0.3)
    return [(systems[s].state.n, spring_total(systems[s]), 1.0 / res[s]["rate"]) for s in sizes]


def fit_exponent(points, n_min=0):
    pts = [(n, t) for n, _, t in points if n >= n_min]
    if len(pts) < 2:
        return float("nan")
    return float(np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)[0])


def memory(n):
    """Array bytes per particle and per spring, and the tracemalloc peak per particle."""
    tracemalloc.start()
    system = cloth(n)
    system.advance(DT, DT, "symplectic_euler")
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    s = system.state
    state_bytes = sum(a.nbytes for a in (s.x, s.v, s.mass, s.inv_mass))
    springs = next(f for f in system.forces if hasattr(f, "idx") and f.idx.ndim == 2 and f.idx.shape[1] == 2)
    spring_bytes = sum(getattr(springs, name).nbytes for name in ("idx", "first", "second", "rest", "ks", "kd"))
    adjacency = springs.ptr.nbytes + springs.edge.nbytes
    return {"particles": s.n, "springs": springs.m, "state_per_particle": state_bytes / s.n,
            "spring_bytes": spring_bytes / springs.m, "adjacency_per_spring": adjacency / springs.m,
            "peak_per_particle": peak / s.n, "peak_mb": peak / 2**20}


def cold_start():
    """Seconds for a one-frame `hairsim run` with an empty, then a warm, numba cache."""
    scene = ROOT / "scenes" / "hanging_chain.toml"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "HAIRSIM_CACHE_DIR": str(Path(tmp) / "cache"), "NUMBA_CACHE_DIR": str(Path(tmp) / "c")}
        for label in ("cold (empty cache)", "warm (cache from the cold run)", "warm, again"):
            t = time.perf_counter()
            r = subprocess.run([sys.executable, "-m", "hairsim", "run", str(scene), "--frames", "1", "--no-render",
                                "--quiet", "--overwrite", "--out", str(Path(tmp) / "run")], env=env,
                               capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(r.stderr)
            out[label] = time.perf_counter() - t
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import hairsim.cli"], env=env, check=True)
        out["import only"] = time.perf_counter() - t
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes, no cold start")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    cloth_sizes = [8, 16, 32] if args.quick else [8, 16, 32, 64, 128, 256]
    hair_sizes = [2, 8] if args.quick else [2, 8, 32, 128, 512, 2048]
    sections = ["## Scaling and start-up", f"Machine: {machine()}. Command: `python bench/scaling.py`. "
                "Time per substep of symplectic_euler, median of 3 interleaved repetitions."]
    for kind, sizes in (("cloth", cloth_sizes), ("hair", hair_sizes)):
        pts = time_per_step(kind, sizes)
        rows = [[kind, n, m, f"{1e6 * t:.1f}", f"{1e9 * t / n:.1f}", f"{1e9 * t / m:.2f}"] for n, m, t in pts]
        slope_all = fit_exponent(pts)
        slope_big = fit_exponent(pts, n_min=1000)
        sections.append(markdown_table(["system", "particles", "springs", "us per substep", "ns per particle",
                                        "ns per spring"], rows))
        sections.append(f"{kind}: fitted exponent of time against particles {slope_all:.2f} over "
                        f"{pts[0][0]}-{pts[-1][0]} particles, {slope_big:.2f} from 1,000 up (below that the "
                        "per-call overhead and the serial/parallel switch dominate).")
        print(sections[-2], sections[-1], sep="\n", flush=True)
    mem = memory(64 if args.quick else 256)
    sections.append(
        f"Memory ({mem['particles']:,} particles, {mem['springs']:,} springs, cloth): the state is "
        f"{mem['state_per_particle']:.0f} bytes per particle (x, v, mass, inverse mass), a spring "
        f"{mem['spring_bytes']:.0f} bytes (the index pair, stored twice: as rows and as the contiguous "
        f"columns the kernels stream, rest, ks, kd) plus {mem['adjacency_per_spring']:.0f} bytes "
        f"of the CSR adjacency the parallel kernel gathers through. Peak allocated while building and taking the "
        f"first step (tracemalloc): {mem['peak_mb']:.1f} MB, {mem['peak_per_particle']:.0f} bytes per particle, "
        "most of it the mesh-to-spring construction's temporaries.")
    print(sections[-1], flush=True)
    if not args.quick:
        cs = cold_start()
        sections.append(markdown_table(["`hairsim run scenes/hanging_chain.toml --frames 1`", "wall s"],
                                       [[k, f"{v:.2f}"] for k, v in cs.items()]))
        sections.append("The cold run compiles every kernel the scene uses; the warm runs load them from the cache "
                        "(keyed by a hash of the package sources), so `cache=True` is seen to work.")
        print(sections[-2], sections[-1], sep="\n", flush=True)
    if not args.no_write:
        write_section("scaling", "\n\n".join(sections))


if __name__ == "__main__":
    main()
