"""Speed against error (work-precision) for every integrator.

    python bench/work_precision.py [--quick] [--no-write]

Cases: the spring-mass oscillator (against its exact solution); a 50-particle hanging
chain released horizontally (1 s), a 32-particle hair strand with all Selle springs
(0.1 s) and a 32 x 32 cloth (0.1 s), against RK4 at 1/1000 of the best integrator's
stable step, a decade below its finest swept step (the issue asks for dt/100 of every
swept step, which costs hours for the cloth). Integrators whose stable step is below
1/100 of the best one's are skipped and named. Each integrator sweeps dt over two decades
down from its stability limit (estimate_dt for explicit ones, 1/60 s for implicit_euler and selle)
and reports wall time per simulated second against the max and RMS position error and
the relative energy error at the end. Writes bench/work_precision_<case>.png and a table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402
from hairsim.scene.assemble import assemble  # noqa: E402
from hairsim.demo import hanging_chain  # noqa: E402
from hairsim.forces import Springs  # noqa: E402
from hairsim.integrators import INTEGRATORS, get  # noqa: E402
from hairsim.mesh import build_cloth, build_hair, validate  # noqa: E402
from hairsim.mesh.generators import cloth_grid, helix_strands  # noqa: E402
from hairsim.stability import estimate_dt  # noqa: E402
from hairsim.state import State  # noqa: E402
from hairsim.system import System  # noqa: E402

HERE = Path(__file__).resolve().parent


def oscillator():
    state = State([[0.0, 0, 0], [1.1, 0, 0]], mass=1.0)
    state.nail(0)
    return System(state, [Springs(np.array([[0, 1]]), [1.0], [100.0], [0.0])])


def chain():
    return hanging_chain(n=50, ks=5000.0, kd=0.05)


def strand():
    body = build_hair(validate(helix_strands([[0, 0, 0]], length=0.3, segments=31, radius=0.01)), density=1e-3,
                      stretch_stiffness=50.0, bending_stiffness=1e-5, twist_stiffness=1e-5, damping=1e-6)
    return assemble([body], drag=1e-4).system


def cloth():
    body = build_cloth(validate(cloth_grid(32, 32)), density=0.15, stretch_stiffness=2000.0, bending_stiffness=1e-5, damping=1e-5)
    body.nailed = np.array([32 * 31, 32 * 32 - 1])
    return assemble([body]).system


IMPLICIT = ("implicit_euler", "selle")  # no stability limit: swept down from 1/60 s
CASES = {"oscillator": (oscillator, 2.0), "chain": (chain, 1.0), "strand": (strand, 0.1), "cloth": (cloth, 0.1)}


def simulate(make, name, dt, t_end):
    system = make()
    integ = get(name)
    frames = max(1, int(round(t_end / min(t_end, 0.05))))
    t0 = time.perf_counter()
    for _ in range(frames):
        system.advance(t_end / frames, dt, integ)
    wall = time.perf_counter() - t0
    return system, wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="oscillator only, 3 steps per sweep")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    cases = {"oscillator": CASES["oscillator"]} if args.quick else CASES
    points = 3 if args.quick else 5
    rows, advice = [], []
    for case, (make, t_end) in cases.items():
        curves, limits = {}, {}
        for name in INTEGRATORS:
            limit = 1 / 60 if name in IMPLICIT else estimate_dt(make(), name, safety=0.9)
            if not np.isfinite(limit) or limit <= 0:
                continue  # no stable step for this case (explicit Euler / midpoint undamped)
            limits[name] = min(limit, t_end / 10)
        best_limit = max(v for k, v in limits.items() if k not in IMPLICIT)
        impractical = sorted(k for k, v in limits.items() if v < 1e-2 * best_limit)
        for k in impractical:  # e.g. explicit Euler on a lightly damped chain: 130x smaller steps than RK4
            del limits[k]
        if impractical:
            advice.append(f"- {case}: skipped {', '.join(impractical)} (stable step below 1/100 of the best)")
        ref_dt = best_limit / 1000  # a decade below the best integrator's finest swept step
        if case == "oscillator":
            w = 10.0
            ref_x = np.array([[0.0, 0, 0], [1.0 + 0.1 * np.cos(w * t_end), 0, 0]])
            ref = make()
            ref.state.x[:] = ref_x
            ref.state.v[:] = [[0, 0, 0], [-0.1 * w * np.sin(w * t_end), 0, 0]]
            e_ref = 0.5 * 100.0 * 0.1**2
        else:
            ref, _ = simulate(make, "rk4", ref_dt, t_end)
            e_ref = ref.energy()
        for name, limit in limits.items():
            simulate(make, name, limit, min(t_end, 10 * limit))  # warm-up: load the compiled kernels
            for dt in limit * np.logspace(0, -2, points):
                system, wall = simulate(make, name, dt, t_end)
                n = ref.state.n
                err = np.linalg.norm(system.state.x[:n] - ref.state.x, axis=1)
                finite = np.all(np.isfinite(err))
                e_err = abs(system.energy() - e_ref) / max(abs(e_ref), 1e-30) if finite else np.inf
                curves.setdefault(name, []).append((wall / t_end, err.max() if finite else np.inf,
                                                    np.sqrt(np.mean(err**2)) if finite else np.inf, e_err, dt))
                rows.append([case, name, f"{dt:.2e}", f"{wall / t_end:.3g}", f"{err.max():.2e}" if finite else "inf",
                             f"{np.sqrt(np.mean(err**2)):.2e}" if finite else "inf", f"{e_err:.1e}"])
        best = None
        for name, pts in curves.items():
            ok = [p for p in pts if p[1] <= 1e-3]
            if ok:
                cheapest = min(ok, key=lambda p: p[0])
                if best is None or cheapest[0] < best[1][0]:
                    best = (name, cheapest)
        if best:
            advice.append(f"- **{case}**: `{best[0]}` reaches 1 mm max error at dt = {best[1][4]:.2g} s, "
                          f"{best[1][0]:.3g} s of wall time per simulated second.")
        else:
            advice.append(f"- **{case}**: no swept integrator reached 1 mm; the smallest error is in the table.")
        if not args.no_write:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, axes = plt.subplots(1, 2, figsize=(10, 4))
            for name, pts in curves.items():
                pts = [p for p in pts if np.isfinite(p[1]) and p[1] > 0]
                if pts:
                    axes[0].loglog([p[1] for p in pts], [p[0] for p in pts], "o-", label=name)
                    axes[1].loglog([max(p[3], 1e-17) for p in pts], [p[0] for p in pts], "o-", label=name)
            axes[0].set_xlabel("max position error at the end [m]")
            axes[1].set_xlabel("relative energy error at the end")
            for ax in axes:
                ax.set_ylabel("wall time per simulated second [s]")
                ax.grid(True, which="both", alpha=0.3)
            axes[0].legend(fontsize=7)
            fig.suptitle(f"work-precision: {case}")
            fig.tight_layout()
            fig.savefig(HERE / f"work_precision_{case}.png", dpi=80)
            plt.close(fig)
        print(f"{case} done", flush=True)
    body = "\n\n".join([
        "## Speed against error (work-precision)",
        f"Machine: {machine()}. Command: `python bench/work_precision.py`. Reference: the exact solution "
        "(oscillator) or RK4 at 1/1000 of the best stable step (see the module docstring). Plots: `bench/work_precision_<case>.png`.",
        "### Recommendation (cheapest run with a max position error <= 1 mm)", "\n".join(advice),
        markdown_table(["case", "integrator", "dt [s]", "wall s / sim s", "max error [m]", "RMS error [m]",
                        "energy error"], rows)])
    publish("work_precision", body, not args.no_write)


if __name__ == "__main__":
    main()
