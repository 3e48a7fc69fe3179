"""Symplectic integrators for second-order systems; they use ``State`` (x and v) directly.

Source: E. Hairer, C. Lubich and G. Wanner, "Geometric Numerical Integration"
(Springer, 2006), ch. I.1 (symplectic Euler) and I.3 (Stoermer-Verlet); also
"Geometric numerical integration illustrated by the Stoermer-Verlet method",
Acta Numerica 12 (2003).

For conservative forces neither shows secular energy drift: the energy error stays
bounded, O(h) for symplectic Euler and O(h^2) for Verlet.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from numba.extending import overload

from .._jit import OVERLOAD_OPTIONS, PARALLEL_MIN_ITEMS, njit, pnjit, prange
from .. import collide
from ..forces.protocol import accumulate, acceleration, each_accumulate_inline, fused_kick_drift, straight
from ..model import total_force
from .protocol import register


@njit(inline="always")
def _kick_drift_one(i, x, v, f, inv_mass, h):
    w = h * inv_mass[i]
    for c in range(3):
        v[i, c] += w * f[i, c]
        x[i, c] += h * v[i, c]


@pnjit
def _kick_drift_parallel(x, v, f, inv_mass, h):
    for i in prange(x.shape[0]):
        _kick_drift_one(i, x, v, f, inv_mass, h)


@njit
def _kick_drift(x, v, f, inv_mass, h):
    if x.shape[0] >= PARALLEL_MIN_ITEMS:
        _kick_drift_parallel(x, v, f, inv_mass, h)
        return
    for i in range(x.shape[0]):
        _kick_drift_one(i, x, v, f, inv_mass, h)


@njit
def _kick(v, f, inv_mass, a):
    for i in range(v.shape[0]):
        w = a * inv_mass[i]
        for c in range(3):
            v[i, c] += w * f[i, c]


@njit
def _drift(x, v, h):
    for i in range(x.shape[0]):
        for c in range(3):
            x[i, c] += h * v[i, c]


class SymplecticParams(NamedTuple):
    order: int


class VerletParams(NamedTuple):
    order: int


class SymplecticWork(NamedTuple):
    f: np.ndarray  # (n, 3) force accumulator


class VerletWork(NamedTuple):
    f: np.ndarray
    valid: np.ndarray  # (1,) bool: f holds the force at the current state


def _others(forces, fuse, uses_f, x, v, m, t, f):
    """Accumulate every force but number ``fuse`` and the uniform accelerations into f
    (when ``uses_f``); return the sum of the uniform accelerations, a_0 + (a_1 + (... +
    0.0)) (njit, written out per force)."""


def _fuse(forces, fuse, x, v, f, uses_f, a0, a1, a2, m, inv_mass, h):
    """Run the fused kick-drift of force number ``fuse`` (njit, written out per force)."""


@overload(_others, inline="always", jit_options=OVERLOAD_OPTIONS)
def _others_impl(forces, fuse, uses_f, x, v, m, t, f):
    lines = []
    sums = ["0.0", "0.0", "0.0"]
    for k in range(len(forces)):
        lines += [f"a{k}, b{k}, c{k} = 0.0, 0.0, 0.0",
                  f"if fuse != {k}:",
                  f"    ok, g0, g1, g2 = acceleration(forces[{k}])",
                  "    if ok:",
                  f"        a{k}, b{k}, c{k} = g0, g1, g2",
                  "    elif uses_f:",
                  f"        accumulate(forces[{k}], x, v, m, t, f)"]
    for k in reversed(range(len(forces))):
        sums = [f"({c}{k} + {rest})" for c, rest in zip("abc", sums)]
    lines.append(f"return {sums[0]}, {sums[1]}, {sums[2]}")
    return straight("forces, fuse, uses_f, x, v, m, t, f", lines,
                    {"acceleration": acceleration, "accumulate": accumulate})


@overload(_fuse, inline="always", jit_options=OVERLOAD_OPTIONS)
def _fuse_impl(forces, fuse, x, v, f, uses_f, a0, a1, a2, m, inv_mass, h):
    lines = []
    for k in range(len(forces)):
        lines += [f"if fuse == {k}:", f"    fused_kick_drift(forces[{k}], x, v, f, uses_f, a0, a1, a2, m, inv_mass, h)"]
    return straight("forces, fuse, x, v, f, uses_f, a0, a1, a2, m, inv_mass, h", lines,
                    {"fused_kick_drift": fused_kick_drift})


@njit(inline="always")
def _fused_step(forces, fuse, f, x, v, m, inv_mass, t, h, uses_f):
    """Uniform accelerations (gravity) and the fusing force go into one pass over the
    particles; every other force is accumulated into f first."""
    if uses_f:
        f[:] = 0.0
    a0, a1, a2 = _others(forces, fuse, uses_f, x, v, m, t, f)
    _fuse(forces, fuse, x, v, f, uses_f, a0, a1, a2, m, inv_mass, h)


@njit(inline="always")
def _symplectic_euler(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    if flags.fuse >= 0:
        _fused_step(forces, flags.fuse, work.f, x, v, m, inv_mass, t, h, flags.fuse_uses_f)
    else:
        f = work.f  # model.total_force, with the force loop inlined (small systems)
        f[:] = 0.0
        each_accumulate_inline(forces, x, v, m, t, f)
        if flags.has_colliders:
            collide.contact_forces(colliders, x, v, inv_mass, t, f)
        _kick_drift(x, v, f, inv_mass, h)


@njit(inline="always")
def _verlet(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    f = work.f
    if not work.valid[0] or flags.velocity_dependent or flags.has_scripts:
        # f(x_n, v_n), not f(x_n, v_half); also after scripts or collisions moved x, v
        total_force(forces, colliders, flags, x, v, m, inv_mass, t, f)
    _kick(v, f, inv_mass, 0.5 * h)
    _drift(x, v, h)
    total_force(forces, colliders, flags, x, v, m, inv_mass, t + h, f)
    _kick(v, f, inv_mass, 0.5 * h)
    work.valid[0] = True


class SymplecticEuler:
    """Semi-implicit (symplectic) Euler: v <- v + h f(x, v)/m; x <- x + h v. Order 1.

    Forces see the state at the start of the step (all springs see the same x, v). A
    force that can (large spring sets) gathers its share in the same pass that updates
    the particles."""

    name, order, explicit = "symplectic_euler", 1, True
    source = "Hairer, Lubich & Wanner, Geometric Numerical Integration, I.1"

    def pack(self, model, n: int) -> SymplecticParams:
        return SymplecticParams(1)

    def workspace(self, model, n: int) -> SymplecticWork:
        return SymplecticWork(np.empty((n, 3)))

    def amplification(self, h, lam, gamma):
        kick = np.array([[1.0, 0.0], [-h * lam, 1.0 - h * gamma]])
        drift = np.array([[1.0, h], [0.0, 1.0]])
        return drift @ kick


class VelocityVerlet:
    """Velocity (Stoermer-) Verlet, kick-drift-kick. Order 2 for position-dependent forces,
    order 1 as soon as any force depends on velocity (drag, spring damping).

    v_half = v + h/2 f(x, v)/m;  x' = x + h v_half;  v' = v_half + h/2 f(x', v_half)/m.
    The second half-kick sees damping at the half-step velocity, not the end one, so the
    damping term is first order (tests/integrators/test_orders.py fits both orders). When no force depends on
    velocity, the end-of-step force is reused as the next start-of-step force (one
    evaluation per substep, the same numbers); otherwise it is re-evaluated at (x, v).
    """

    name, order, explicit = "velocity_verlet", 2, True
    source = "Hairer, Lubich & Wanner, Geometric Numerical Integration, I.3"

    def pack(self, model, n: int) -> VerletParams:
        return VerletParams(2)

    def workspace(self, model, n: int) -> VerletWork:
        return VerletWork(np.empty((n, 3)), np.zeros(1, np.bool_))

    def begin(self, work) -> None:
        work.valid[0] = False  # a frame starts from a state the last force has not seen

    def amplification(self, h, lam, gamma):
        # half kick with the velocity-dependent force at the old velocity, drift, half
        # kick with the force at (x_new, v_half)
        half = np.array([[1.0, 0.0], [-0.5 * h * lam, 1.0 - 0.5 * h * gamma]])
        drift = np.array([[1.0, h], [0.0, 1.0]])
        return half @ drift @ half


register(SymplecticParams, _symplectic_euler)
register(VerletParams, _verlet)
