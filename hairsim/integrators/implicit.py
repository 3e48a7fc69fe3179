"""Implicit integrators over the forces' Jacobian blocks (``linalg``): they use State and
the element blocks every force writes, never a force itself.

``ImplicitEuler``: backward Euler with one Newton step (Baraff & Witkin 1998, "Large Steps
in Cloth Simulation", section 3). Order 1, unconditionally stable for the linearised
system. Each substep solves

    (M + h C + h^2 K) dv = h (f0 - h K v0),   v1 = v0 + dv,   x1 = x0 + h v1

with K = -df/dx (each force's positive semi-definite projection: springs clamp their
transverse term at 0, altitude springs keep their Gauss-Newton part) and C = -df/dv.
Forces without a Jacobian (fields, Python forces) act explicitly through f0.

``Selle``: the semi-implicit springs of Selle, Lentine & Fedkiw 2008; see its docstring.

Both solve with the preconditioned CG of ``linalg.pcg`` and report iterations, the final
relative residual and the solves that hit their iteration cap.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import njit
from ..forces.protocol import each_jacobian
from ..linalg import pcg
from ..model import total_force
from .protocol import CAPPED, ITERATIONS, RESIDUAL, register

PRECONDITIONERS = pcg.PRECONDITIONERS


class ImplicitParams(NamedTuple):
    tol: float  # relative CG residual
    max_iterations: int
    selle: bool  # two frozen-direction half steps instead of one backward Euler step
    plan: pcg.Plan


class ImplicitWork(NamedTuple):
    f: np.ndarray  # (n, 3) forces
    rhs: np.ndarray
    ap: np.ndarray
    dv: np.ndarray  # (n, 3) warm start: the last solution of the first solve
    dv2: np.ndarray  # and of the second (Selle)
    cg: pcg.Work


@njit
def _solve(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, hb, hk, dv, stats):
    """Solve (M + hb C + hk K) dv = hb f - hk K v at (x, v, t), K along the spring
    directions only for Selle; dv is the warm start and the result."""
    free = inv_mass > 0.0
    total_force(forces, colliders, flags, x, v, m, inv_mass, t, work.f)
    each_jacobian(forces, x, v, m, t, blocks)
    if integ.selle:
        blocks.pair_kx[:] = 0.0  # the paper's spring force: stiffness along d only
    pcg.product(blocks, m, False, hk, 0.0, v, work.ap, integ.plan)
    n = x.shape[0]
    for i in range(n):
        for c in range(3):
            work.rhs[i, c] = (hb * work.f[i, c] - work.ap[i, c]) if free[i] else 0.0
    it, residual = pcg.solve(blocks, m, hk, hb, free, work.rhs, dv, integ.tol, integ.max_iterations, integ.plan,
                             work.cg)
    stats[ITERATIONS] += it
    stats[RESIDUAL] = max(stats[RESIDUAL], residual)
    if it >= integ.max_iterations and residual > integ.tol:
        stats[CAPPED] += 1
    return free


@njit(inline="always")
def _step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    # backward Euler: the whole step; Selle: 1. the velocity half step at x0
    hb, hk = (0.5 * h, 0.5 * h * h) if integ.selle else (h, h * h)
    dv = work.dv
    free = _solve(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, hb, hk, dv, stats)
    # the positions with the new (Selle: half-step) velocity; limits, scripts and
    # collisions then adjust both
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                v[i, c] += dv[i, c]
                x[i, c] += h * v[i, c]


@njit(inline="always")
def _finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    if not integ.selle:
        return
    # Selle 3. the velocity update: the second half step at x1
    dv = work.dv2
    free = _solve(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, 0.5 * h, 0.5 * h * h, dv,
                  stats)
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                v[i, c] += dv[i, c]


register(ImplicitParams, _step, _finish)


class ImplicitEuler:
    """Backward Euler, one Newton step, PCG (Baraff & Witkin 1998). Order 1.

    ``tol`` is the CG's relative residual, ``max_iterations`` its limit. ``preconditioner``
    is "band" (the block-banded Cholesky of ``linalg.band``: exact for hair strands, block
    Jacobi plus the near couplings elsewhere), "jacobi", or "auto" (the default): the band
    where it holds every coupling (hair, chains), else Jacobi (cloth and volumes, where
    the partial band measured 2x slower per frame for the same iterations).
    """

    name, order, explicit = "implicit_euler", 1, False
    source = "Baraff & Witkin 1998, Large Steps in Cloth Simulation, section 3"
    _selle = False

    def __init__(self, tol: float = 1e-4, max_iterations: int = 200, preconditioner: str = "auto"):
        if not (0 < tol < 1) or max_iterations < 1:
            raise ValueError(f"{self.name} needs 0 < tol < 1 and max_iterations >= 1")
        if preconditioner not in PRECONDITIONERS:
            raise ValueError(f"unknown preconditioner {preconditioner!r}; expected one of {', '.join(PRECONDITIONERS)}")
        self.tol, self.max_iterations = float(tol), int(max_iterations)
        self.preconditioner = preconditioner

    def pack(self, model, n: int) -> ImplicitParams:
        """The parameters and the preconditioner's plan for the model's couplings."""
        return ImplicitParams(self.tol, self.max_iterations, self._selle, pcg.plan(model.blocks, n, self.preconditioner))

    def workspace(self, model, n: int) -> ImplicitWork:
        z = lambda: np.zeros((n, 3))  # noqa: E731
        return ImplicitWork(z(), z(), z(), z(), z(), pcg.workspace(n))


class Selle(ImplicitEuler):
    """Semi-implicit springs of Selle, Lentine & Fedkiw 2008 ("A Mass Spring Model for Hair
    Simulation", section 4), in the update order of their time integration (after Bridson,
    Marino & Fedkiw 2003): velocity half step, positions, velocity update.

    The paper's spring force freezes the direction d at the current positions and looks a
    full step ahead along it, F = ks (r - L) d + (h ks + kd) ((v_j - v_i) . d) d, linear in
    the unknown velocity. Each velocity update is then one SPD system for any stiffness,
    (M + h/2 D + h^2/2 K) dv = h/2 (f - h K v) with K = sum ks d d^T, D = sum kd d d^T
    (altitude springs alike along their gradient), solved by ``implicit_euler``'s PCG:

    1. v_h = v0 + h/2 M^-1 F(x0, v_h)   (directions frozen at x0)
    2. x1 = x0 + h v_h, then strain limits, scripted particles and collisions
    3. v1 = v_h + h/2 M^-1 F(x1, v1)   (directions frozen at x1)

    On a linear spring of frequency w the step's spectral radius is 1/(1 + h^2 w^2/2): it
    damps stiff modes (-> 0 as h w -> inf, like backward Euler), so no stiffness is too
    stiff; the step is bounded instead by how far the frozen directions rotate in it. Order
    1. Two variants measured while building this and rejected: looking half a step ahead
    (h^2/4) leaves a mode that flips sign each step undamped, and the extrapolation
    v1 = 2 v_h - v0 (trapezoidal) pumps energy into stiff rotating springs; both gain
    energy without bound on a swinging stiff chain.
    """

    name, order = "selle", 1
    source = "Selle, Lentine & Fedkiw 2008, A Mass Spring Model for Hair Simulation, section 4"
    _selle = True
