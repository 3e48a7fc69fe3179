"""One timing case, run by ``bench/revisions.py`` inside a checkout of some revision.

    python bench/revision_probe.py CASE REPEATS

Prints one JSON line {"case": ..., "values": [...]} with the case's figure per
repetition. Only API that every revision since the first has (State, System, Springs,
Gravity, advance, build_cloth, build_hair, ImplicitEuler, Selle) is used, so the same file
times old and new code. The ``*_linear`` cases time one linearised backward Euler step a
frame: ``BaraffWitkin`` without the energy check's halving where it exists, else
``ImplicitEuler`` (which was that step until it became Newton's method to a tolerance).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from hairsim.forces import Gravity, Springs
from hairsim.state import State
from hairsim.system import System


def _assemble(bodies, **kw):
    try:
        from hairsim.scene.assemble import assemble
    except ImportError:  # before the scene package
        from hairsim.body import assemble
    return assemble(bodies, **kw).system


def cloth_problem(n):
    """shared/bench-cloth-problem.md: N x N, ks 5000, kd 1, corners pinned."""
    from hairsim.mesh.generators import grid_points, grid_springs

    x = grid_points(n, n, 1.0, 1.0)
    state = State(x, mass=1.0 / n**2)
    state.nail([0, n - 1])
    idx = np.concatenate(list(grid_springs(n, n).values()))
    return System(state, [Gravity(np.array([0, 0, -9.81]), state.mass), Springs.from_positions(x, idx, 5000.0, 1.0)])


def strand():
    n = 32
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(0.0, 0.3, n)
    state = State(x, mass=1e-4)
    state.nail(0)
    i = np.arange(n)
    idx = np.concatenate([np.stack([i[:-k], i[k:]], axis=1) for k in (1, 2, 3)])
    return System(state, [Gravity(np.array([0, 0, -9.81]), state.mass), Springs.from_positions(x, idx, 100.0, 0.01)])


def implicit_cloth():
    from hairsim.mesh import build_cloth, validate
    from hairsim.mesh.generators import cloth_grid

    n = 64
    top = cloth_grid(n, n, 1.0, 1.0)
    top.points[:, 2] = top.points[:, 1]
    top.points[:, 1] = 0.0
    try:  # the moduli of issue 14, or the spring constants of revisions before it
        body = build_cloth(validate(top), density=0.15, stretch_stiffness=2000.0, bending_stiffness=1e-5,
                           damping=2.5e-5)
    except (TypeError, ValueError):
        body = build_cloth(validate(top), density=0.15, stretch=2000.0, bend=2.0, damping=0.05)
    body.nailed = np.array([n * (n - 1), n * n - 1])
    return _assemble([body])


def implicit_hair(strands=1000):
    from hairsim.mesh import build_hair, validate
    from hairsim.mesh.generators import helix_strands

    g = int(np.ceil(np.sqrt(strands)))
    roots = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, g), np.linspace(-0.2, 0.2, g)), -1).reshape(-1, 2)[:strands]
    roots = np.concatenate([roots, np.zeros((strands, 1))], 1)
    return _assemble([build_hair(validate(helix_strands(roots, length=0.3, segments=31, radius=0.01)))], drag=1e-4)


DT = {32: 1e-4, 64: 3e-5, 128: 8e-6, 256: 2e-6}


def _rate(run, seconds=0.4):
    """Calls of ``run`` per second, over about ``seconds``."""
    k, wall = 1, 0.0
    while wall < 0.05:
        t0 = time.perf_counter()
        run(k)
        wall = time.perf_counter() - t0
        k *= 2
    k = max(1, int(k / 2 * seconds / wall))
    t0 = time.perf_counter()
    run(k)
    return k / (time.perf_counter() - t0)


def measure(case: str) -> float:
    if case.startswith("cloth"):  # M springs/s under symplectic Euler
        n = int(case[5:])
        system = cloth_problem(n)
        dt = DT[n]
        system.advance(10 * dt, dt, "symplectic_euler")
        springs = system.forces[-1].m
        return _rate(lambda k: system.advance(k * dt, dt, "symplectic_euler")) * springs / 1e6
    if case == "strand":  # substeps/s, 1,000 substeps a frame
        system = strand()
        system.advance(1e-2, 1e-5, "symplectic_euler")
        return _rate(lambda k: [system.advance(1e-2, 1e-5, "symplectic_euler") for _ in range(k)]) * 1000
    from hairsim import integrators

    kind, name = case.split("_", 1)  # frames/s at h = 1/60, one step a frame
    if kind == "iproblem":  # the same springs in every revision: the solver's own cost
        system = cloth_problem(64)
        integ = getattr(integrators, "BaraffWitkin", integrators.ImplicitEuler)(1e-4, 200, "jacobi")
        if hasattr(integrators, "BaraffWitkin"):
            integ.halvings = 0
        h = 1 / 60
        system.advance(h, h, integ)
        return _rate(lambda k: [system.advance(h, h, integ) for _ in range(k)], seconds=1.0)
    system = implicit_cloth() if kind == "icloth" else implicit_hair()
    if name == "linear":  # one linearised backward Euler step: BaraffWitkin, or implicit_euler before it
        if hasattr(integrators, "BaraffWitkin"):
            integ = integrators.BaraffWitkin(1e-4, 200, "auto", halvings=0)  # the old step had no energy check
        else:
            integ = integrators.ImplicitEuler(1e-4, 200, "auto")
    else:
        integ = (integrators.ImplicitEuler if name == "implicit_euler" else integrators.Selle)(1e-4, 200, "auto")
    h = 1 / 60
    system.advance(h, h, integ)
    return _rate(lambda k: [system.advance(h, h, integ) for _ in range(k)], seconds=1.0)


if __name__ == "__main__":
    case, repeats = sys.argv[1], int(sys.argv[2])
    print(json.dumps({"case": case, "values": [measure(case) for _ in range(repeats)]}))
