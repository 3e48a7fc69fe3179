"""Throughput: the cloth benchmark problem and small systems, against NumPy in the same run.

    python bench/throughput.py [--sizes 32 64 128 256] [--quick] [--no-write]

Reports steps/s, million springs/s, hairsim/NumPy, hairsim/Warp and hairsim/Taichi ratios
(the peers when installed: `pip install -e '.[peers]'`), cpu/wall, agreement of positions
with hairsim's serial kernel, and substeps/s of one 32-particle strand.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.cloth_problem import DT, NumpyCloth, hairsim_cloth, spring_count  # noqa: E402
from bench.common import interleaved, machine, markdown_table, publish  # noqa: E402
from hairsim.demo import hanging_chain  # noqa: E402
from hairsim.forces import Gravity, Springs  # noqa: E402
from hairsim.state import State  # noqa: E402
from hairsim.system import System  # noqa: E402

TARGET_MSPRINGS_256 = 200.0
TARGET_STRAND_SUBSTEPS = 200_000
#: issue 19's small system: one hair strand of 32 particles as the builder makes it (edge,
#: frame and altitude springs on 65 particles, air drag, a global drag, gravity)
HELIX = "helix strand, 32 particles (65 with frames), all of Selle's springs, 1 frame = 1,000 substeps"


def agreement(n: int, steps: int, others: dict) -> dict:
    """max |x - x_ref| after ``steps`` steps; reference: hairsim's serial scatter kernel.
    ``others`` maps a name to a class with step(dt) and positions()."""
    dt = DT[n]
    ref = hairsim_cloth(n, kernel="serial")
    ref.advance(steps * dt, dt, "symplectic_euler")
    fast = hairsim_cloth(n)
    fast.advance(steps * dt, dt, "symplectic_euler")
    x_ref = ref.state.x
    out = {"hairsim": float(np.abs(fast.state.x - x_ref).max())}
    for name, make in {"numpy": NumpyCloth, **others}.items():
        impl = make(n)
        for _ in range(steps):
            impl.step(dt)
        out[name] = float(np.abs(impl.positions() - x_ref).max())
    return out


def peer_classes() -> tuple[dict, list]:
    """The installed peers (Warp, Taichi parallel and serial) and notes on the missing ones."""
    from bench import peers

    classes, notes = {}, []
    for name, why in peers.available().items():
        if why:
            notes.append(f"{name} not installed ({why}); `pip install -e '.[peers]'` adds it.")
        elif name == "warp":
            classes["Warp"] = peers.WarpCloth
        else:
            classes["Taichi"] = peers.TaichiCloth
            classes["Taichi serial"] = lambda n: peers.TaichiCloth(n, serial=True)
    return classes, notes


def cloth(sizes, agreement_steps, peers):
    rows, figures, ratio_rows = [], {}, []
    for n in sizes:
        dt, springs = DT[n], spring_count(n)
        system = hairsim_cloth(n)
        system.advance(10 * dt, dt, "symplectic_euler")  # compile + warm up

        def run_hairsim(k, system=system, dt=dt):
            system.advance(k * dt, dt, "symplectic_euler")

        def stepper(impl, dt=dt):
            def run(k):
                for _ in range(k):
                    impl.step(dt)
                impl.positions()  # waits for asynchronous launches
            return run

        runs = {"hairsim": run_hairsim}
        for name, make in {"NumPy": NumpyCloth, **peers}.items():
            impl = make(n)
            for _ in range(10):
                impl.step(dt)  # compile + warm up
            runs[name] = stepper(impl)
        res = interleaved(runs)
        assert np.all(np.isfinite(system.state.x)) and np.abs(system.state.x).max() < 10, "cloth run not bounded"
        steps = agreement_steps if n <= 128 else max(agreement_steps // 5, 1)
        agree = agreement(n, steps, peers)
        h = res["hairsim"]
        figures[n] = {name: r["rate"] * springs / 1e6 for name, r in res.items()}
        for name, r in res.items():
            key = "numpy" if name == "NumPy" else name
            rows.append([n, name, f"{r['rate']:,.0f}", f"{r['rate'] * springs / 1e6:.1f}",
                         f"{h['rate'] / r['rate']:.2f}x" if name != "hairsim" else "",
                         f"{r['cpu_wall']:.2f}", f"{agree[key]:.1e}"])
        print(f"N={n}: " + ", ".join(f"{k} {v:.0f}" for k, v in figures[n].items()) + " M springs/s", flush=True)
    header = ["N", "implementation", "steps/s", "M springs/s", "hairsim / it", "cpu/wall",
              f"max |x - x_serial| after {agreement_steps} steps (N = 256: a fifth) [m]"]
    return markdown_table(header, rows), figures


def strand_system(n=32, length=0.3):
    """One strand of n particles with stretch, bend (i, i+2) and torsion (i, i+3) springs."""
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(0.0, length, n)
    state = State(x, mass=1e-4)
    state.nail(0)
    i = np.arange(n)
    idx = np.concatenate([np.stack([i[:-k], i[k:]], axis=1) for k in (1, 2, 3)])
    return System(state, [Gravity(np.array([0, 0, -9.81])), Springs.from_positions(x, idx, 100.0, 0.01)])


def small_systems():
    rows, figures = [], {}
    dt = 1e-5
    for label, system, frame in [("strand, 32 particles, 90 springs, 1 frame = 1,000 substeps", strand_system(), 1e-2),
                                 ("strand, 32 particles, 90 springs, 1 frame = 10 substeps", strand_system(), 1e-4),
                                 ("hanging chain, 20 particles", hanging_chain(), 1e-2),
                                 (HELIX, hair_system(1), 1e-2)]:
        substeps = int(round(frame / dt))
        system.advance(frame, dt, "symplectic_euler")

        def run(k, system=system, frame=frame):
            for _ in range(k):
                system.advance(frame, dt, "symplectic_euler")

        rate = interleaved({"x": run})["x"]["rate"] * substeps
        figures[label] = rate
        rows.append([label, f"{rate:,.0f}"])
        print(f"{label}: {rate:,.0f} substeps/s", flush=True)
    return markdown_table(["system (symplectic Euler)", "substeps/s"], rows), figures


def hair_system(strands=1000, collider=False):
    """Strands x 32 particles with all of Selle's springs (edge, bend, torsion, altitude)."""
    from hairsim.scene.assemble import assemble
    from hairsim.collide import Sphere
    from hairsim.mesh import build_hair, validate
    from hairsim.mesh.generators import helix_strands

    g = int(np.ceil(np.sqrt(strands)))
    roots = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, g), np.linspace(-0.2, 0.2, g)), -1).reshape(-1, 2)[:strands]
    roots = np.concatenate([roots, np.zeros((strands, 1))], 1)
    body = build_hair(validate(helix_strands(roots, length=0.3, segments=31, radius=0.01)), density=1e-3,
                      stretch_stiffness=50.0, bending_stiffness=1e-5, twist_stiffness=1e-5, damping=1e-6)
    system = assemble([body], drag=1e-4).system
    if collider:  # a ball rising from 1 cm below the tips (z = -0.3) to 5 cm into the hair in 50 ms
        system.colliders.append(Sphere(center=(0.0, 0.0, -0.46), radius=0.15, friction=0.2, times=(0.0, 0.05),
                                       centers=((0.0, 0.0, -0.46), (0.0, 0.0, -0.40))))
    return system


def volume_system(k=20):
    from hairsim.scene.assemble import assemble
    from hairsim.mesh import build_volume, validate
    from hairsim.mesh.generators import tet_box

    body = build_volume(validate(tet_box(k, size=(0.2, 0.2, 0.2))), density=1000.0, youngs_modulus=2e5,
                        damping=1e-3)
    body.nailed = np.arange(k + 1)  # one bottom edge row
    return assemble([body]).system


def large_systems(quick=False):
    """Hair with and without a sphere collider, and a tetrahedralised box: substeps/s."""
    dt = 1e-5
    cases = [("hair 1000 x 32, Selle springs", lambda: hair_system(10 if quick else 1000)),
             ("hair 1000 x 32, Selle springs, sphere collider", lambda: hair_system(10 if quick else 1000, True)),
             ("volume 20^3 box (Kuhn tets, edge + altitude springs)", lambda: volume_system(3 if quick else 20))]
    runs, meta = {}, {}
    for label, make in cases:
        system = make()
        system.advance(10 * dt, dt, "symplectic_euler")

        def run(k, system=system):
            system.advance(k * dt, dt, "symplectic_euler")

        runs[label] = run
        springs = sum(f.m for f in system.forces if hasattr(f, "m"))
        meta[label] = (system, springs)
    res = interleaved(runs)
    rows = []
    for label, r in res.items():
        system, springs = meta[label]
        assert np.all(np.isfinite(system.state.x)), label
        contacts = ""
        if system.colliders:
            c = system.colliders[0]
            d = np.linalg.norm(system.state.x - np.asarray(c.centers[-1]), axis=1)
            contacts = f" ({int(np.sum(d < c.radius + 1e-3))} particles in contact at the end)"
        rows.append([label + contacts, f"{system.state.n:,}", f"{springs:,}", f"{r['rate']:,.0f}",
                     f"{r['rate'] * springs / 1e6:.0f}", f"{r['cpu_wall']:.2f}"])
        print(rows[-1], flush=True)
    return markdown_table(["system (symplectic Euler, dt = 1e-5)", "particles", "springs (incl. altitude terms)",
                           "substeps/s", "M springs/s", "cpu/wall"], rows)


def stream_bandwidth(mb: int = 256) -> dict:
    """STREAM-like copy bandwidth [GB/s] (bytes = 2 x array size): NumPy on one thread and
    a numba prange copy on all threads; median of 5."""
    import statistics
    import time

    from numba import njit, prange

    @njit(parallel=True, cache=False)
    def pcopy(a, b):
        for i in prange(a.shape[0]):
            b[i] = a[i]

    a = np.ones(mb * 2**20 // 8)
    b = np.empty_like(a)
    pcopy(a, b)
    out = {}
    for name, fn in (("numpy, 1 thread", lambda: np.copyto(b, a)), ("numba prange", lambda: pcopy(a, b))):
        times = []
        for _ in range(5):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        out[name] = 2 * a.nbytes / statistics.median(times) / 1e9
    return out


# Compulsory bytes per spring per step of the lowest-traffic scheme (the problem's formula,
# float64, N = 256): a CSR gather reads an int32 neighbour and a rest length per directed
# edge, and per particle x, v, 1/m and a row pointer and writes x', v'.
def bytes_per_spring(n: int = 256, b: int = 8) -> float:
    s, parts = spring_count(n), n * n
    return (2 * s * (4 + b) + parts * (13 * b + 4)) / s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 128, 256])
    ap.add_argument("--quick", action="store_true", help="smallest size only, short agreement run")
    ap.add_argument("--no-write", action="store_true", help="do not update bench/RESULTS.md")
    ap.add_argument("--no-peers", action="store_true", help="skip Warp and Taichi even when installed")
    args = ap.parse_args(argv)
    sizes = [32] if args.quick else args.sizes
    where = machine()
    print(where, flush=True)
    peers, peer_notes = ({}, ["peers skipped (--no-peers)"]) if args.no_peers else peer_classes()
    cloth_table, cloth_figs = cloth(sizes, 20 if args.quick else 1000, peers)
    small_table, small_figs = small_systems()
    large_table = large_systems(args.quick)
    verdicts = []
    if 256 in cloth_figs:
        got = cloth_figs[256]["hairsim"]
        verdicts.append(f"- N = 256 float64: {got:.0f} M springs/s against a target of "
                        f"{TARGET_MSPRINGS_256:.0f}: {'met' if got >= TARGET_MSPRINGS_256 else 'MISSED'}.")
    if not args.quick:
        bw = stream_bandwidth()
        best = max(bw.values())
        bound = best * 1e9 / bytes_per_spring() / 1e6
        verdicts.append("- memory-traffic bound: copy bandwidth " + ", ".join(f"{k} {v:.1f} GB/s" for k, v in bw.items())
                        + f"; at {bytes_per_spring():.0f} compulsory bytes per spring per step that bounds any "
                        f"implementation near {bound:.0f} M springs/s at N = 256"
                        + (f"; hairsim reaches {cloth_figs[256]['hairsim'] / bound:.0%} of it." if 256 in cloth_figs
                           else "."))
    for peer in ("Warp", "Taichi"):
        if peer not in peers:
            continue
        ratios = {n: f["hairsim"] / max(f[peer], f.get(peer + " serial", 0.0)) for n, f in cloth_figs.items()}
        worst = min(ratios.values())
        verdicts.append(f"- at least 2x {peer} (its faster variant) at every N: "
                        + ", ".join(f"N = {n}: {r:.2f}x" for n, r in ratios.items())
                        + f": {'met' if worst >= 2 else 'MISSED'}.")
    strand = small_figs[HELIX]
    verdicts.append(f"- one 32-particle helix strand with all its springs: {strand:,.0f} substeps/s against a target of "
                    f"{TARGET_STRAND_SUBSTEPS:,}: {'met' if strand >= TARGET_STRAND_SUBSTEPS else 'MISSED'}.")
    body = "\n\n".join([
        "## Throughput: the cloth benchmark problem (symplectic Euler, float64)",
        f"Machine: {where}.",
        "Command: `python bench/throughput.py`. Median of 3 interleaved repetitions of ~0.4 s each. "
        "Agreement: max |x - x_ref| against hairsim's serial scatter kernel after the given number of steps "
        "(N = 256: a fifth of the steps, to keep NumPy's share short).",
        cloth_table, "Warp runs its CPU kernels on one thread; Taichi's parallel for uses both cores with atomic "
        "adds, its serial variant one. float32: hairsim's State is float64 by contract (STYLE.md), so no float32 "
        "row; the peers' float32 speed is within a few percent of their float64 on this CPU (measured by hand, "
        "Warp N = 32: 98 against 94 M springs/s).\n\n" + "\n".join(f"- {note}" for note in peer_notes),
        "### Hair and volumes", large_table, "The altitude terms cost several springs each (a signed "
        "distance and its 12-component gradient); the collider adds a contact-force pass and a CCD pass per "
        "substep.",
        "### Small systems: substeps/s (per-call overhead included)", small_table,
        "### Verdict", "\n".join(verdicts)])
    publish("throughput", body, not args.no_write)


if __name__ == "__main__":
    main()
