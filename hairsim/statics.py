"""Static equilibrium: the rest shape of a system under its loads (gravity, fields).

``settle`` solves f(x) = 0 over the free particles (velocities zero) by Newton's method
on the total potential energy, with the stiffness every force writes as element blocks
(``linalg.blocks``, positive semi-definite: springs clamp their transverse term, altitude
springs keep their Gauss-Newton part), a Levenberg shift that grows when a step fails to
lower the energy, and a backtracking line search (Nocedal & Wright, "Numerical
Optimization", 2nd ed., algorithms 3.1 and 10.5 in spirit). Small systems are solved
densely; large ones by the preconditioned CG of ``linalg.pcg``.

Used by the material calibration tests and ``bench/materials.py``: a beam's droop is a
static quantity, and settling by dynamics would measure the damping as much as the beam.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import njit
from .forces.protocol import jacobian_all
from .linalg import pcg
from .linalg.blocks import dense
from .system import _potential as _energy
from .system import _total_force as _force

DENSE_LIMIT = 2400  # free coordinates up to which the Newton system is solved densely


class Settled(NamedTuple):
    iterations: int
    residual: float  # max |f| over free particles [N] at the end
    converged: bool


@njit
def _jacobian(model, x, v, m, t):
    jacobian_all(model.forces, x, v, m, t, model.blocks)


def _newton_direction(packed, state, free, f, shift, tol):
    n = state.n
    if 3 * int(free.sum()) <= DENSE_LIMIT:
        cols = np.repeat(free, 3)
        k = dense(packed.blocks, n)[np.ix_(cols, cols)]
        k[np.diag_indices_from(k)] += shift * np.repeat(state.mass[free], 3)
        dx = np.zeros((n, 3))
        dx[free] = np.linalg.solve(k, f[free].reshape(-1)).reshape(-1, 3)
        return dx
    pl = pcg.plan(packed.blocks, n, "jacobi")
    dx = np.zeros((n, 3))
    rhs = np.where(free[:, None], f, 0.0)
    pcg.solve(packed.blocks, shift * state.mass, 1.0, 0.0, free, rhs, dx, tol, 50 * n, pl, pcg.workspace(n),
              *pcg.no_filter(n))
    return dx


def settle(system, tol: float = 1e-6, max_iterations: int = 200) -> Settled:
    """Move ``system``'s free particles to static equilibrium (in place; v set to 0).

    Converged when the largest free force is below ``tol`` times the largest free
    particle's weight scale (|f| relative to m g with g = 9.81), or below the rounding
    floor of the stiffest element (64 eps k_max |x|_max)."""
    state = system.state
    state.v[:] = 0.0
    free = state.inv_mass > 0
    packed = system.packed
    m, inv_mass, t = state.mass, state.inv_mass, state.t
    f = np.zeros((state.n, 3))
    scale = max(float(np.max(state.mass[free], initial=0.0)) * 9.81, 1e-300)
    shift = 1e-8
    for it in range(max_iterations):
        _force(packed, state.x, state.v, m, inv_mass, t, f)
        residual = float(np.max(np.abs(f[free]), initial=0.0))
        _jacobian(packed, state.x, state.v, m, t)
        b = packed.blocks
        k_max = max(float(np.max(b.pair_k, initial=0.0)), float(np.max(b.rank_k, initial=0.0)),
                    float(np.max(b.point_k, initial=0.0)))
        floor = 64 * np.finfo(float).eps * k_max * float(np.max(np.abs(state.x), initial=0.0))
        if residual <= max(tol * scale, floor):
            return Settled(it, residual, True)
        e0 = _energy(packed, state.x, m, t)
        dx = _newton_direction(packed, state, free, f, shift, 1e-3 * tol)
        slope = float(np.sum(f * dx))  # -dE/dalpha at alpha = 0
        x0 = state.x.copy()
        alpha = 1.0
        while alpha > 1e-6:
            state.x[:] = x0 + alpha * dx
            if _energy(packed, state.x, m, t) <= e0 - 1e-4 * alpha * slope:
                break
            _force(packed, state.x, state.v, m, inv_mass, t, f)  # energy changes below rounding:
            if float(np.max(np.abs(f[free]), initial=0.0)) < 0.5 * residual:  # the force decides
                break
            alpha *= 0.5
        else:
            state.x[:] = x0
            shift = shift * 100.0 if shift < 1e6 else shift
            continue
        shift = max(shift * 0.1, 1e-12) if alpha == 1.0 else shift * 10.0
    _force(packed, state.x, state.v, m, inv_mass, t, f)
    residual = float(np.max(np.abs(f[free]), initial=0.0))
    return Settled(max_iterations, residual, residual <= max(tol * scale, floor))
