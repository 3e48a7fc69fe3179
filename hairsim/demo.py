"""The built-in hanging-chain demo: a chain of springs nailed at the top, released
horizontally, swinging down and settling under gravity and drag."""

from __future__ import annotations

import numpy as np

from .forces import Drag, Gravity, Springs
from .state import State
from .system import System


def hanging_chain(n: int = 20, length: float = 1.0, total_mass: float = 0.2, ks: float = 2000.0,
                  kd: float = 0.05, drag: float = 0.002) -> System:
    """A horizontal chain of ``n`` particles along +x, particle 0 nailed at the origin;
    ``drag`` [N s/m] on each particle."""
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(0.0, length, n)
    state = State(x, mass=total_mass / n)
    state.nail(0)
    idx = np.stack([np.arange(n - 1), np.arange(1, n)], axis=1)
    return System(state, [Gravity(np.array([0.0, 0.0, -9.81])), Drag.uniform(drag * n / total_mass, n),
                          Springs.from_positions(x, idx, ks, kd)])


def run_demo(frames: int = 60, fps: float = 30.0, dt: float = 2e-4, integrator: str = "symplectic_euler",
             out=print) -> System:
    system = hanging_chain()
    springs = system.forces[-1]
    out(f"hanging chain: {system.state.n} particles, {springs.m} springs, {integrator}, dt = {dt:g} s")
    out(f"{'frame':>5} {'t [s]':>7} {'tip x [m]':>10} {'tip z [m]':>10} {'max strain':>11} {'energy [J]':>11}")
    for frame in range(frames + 1):
        if frame:
            system.advance(1.0 / fps, dt, integrator)
        tip = system.state.x[-1]
        out(f"{frame:5d} {system.t:7.3f} {tip[0]:10.4f} {tip[2]:10.4f} "
            f"{springs.strain(system.state.x).max():11.2e} {system.energy():11.4f}")
    return system
