"""The backtracking line search of implicit_euler's Newton iterations (Gast, Schroeder,
Stomakhin, Jiang & Teran 2015, section 5: backward Euler as the minimisation of the
incremental potential Psi, ``integrators.implicit``), and the residual floor below which
rounding, not the iteration, decides.

Along the Newton direction delta from the iterate dv, Psi(alpha) is evaluated with the
potential exact and the damping C and the non-potential forces f - f(x, 0) frozen at the
iterate; the step length halves from 1 until Psi decreases by the Armijo fraction of its
slope (Nocedal & Wright, Numerical Optimization, 3.1), or changes by less than rounding.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..forces.protocol import each_accumulate, energy_all
from ..linalg import pcg

ARMIJO = 1e-4
HALVINGS = 12


@njit
def rounding_floor(blocks, x, h):
    """The residual below which rounding in the stiffest element decides: 64 eps h k |x|."""
    k = 0.0
    for e in range(blocks.pair_k.shape[0]):
        k = max(k, blocks.pair_k[e], blocks.pair_kx[e])
    for e in range(blocks.rank_k.shape[0]):
        k = max(k, blocks.rank_k[e])
    for e in range(blocks.point_k.shape[0]):
        k = max(k, blocks.point_k[e])
    return 64.0 * 2.220446049250313e-16 * h * k * np.abs(x).max() * np.sqrt(x.shape[0])


@njit
def line_search(forces, blocks, work, x, m, t1, h, free, plan):
    """The step length along work.delta from the iterate (x, work.dv) that decreases Psi
    (Armijo), by halving from 1 (at most HALVINGS times). The non-potential forces f - f(x, 0)
    and the damping C are frozen at the iterate."""
    delta, dv, f, fpos = work.delta, work.dv, work.f, work.fpos
    fpos[:] = 0.0
    each_accumulate(forces, x, work.zero, m, t1, fpos)
    slope = -pcg.dot(work.rhs, delta, free)  # dPsi/dalpha at 0 (< 0)
    if slope >= 0.0:
        return 0.0
    pcg.product(blocks, m, False, 0.0, 1.0, delta, work.ap, plan)
    dcd = pcg.dot(delta, work.ap, free)
    dmd, dvmd, fnp = 0.0, 0.0, 0.0
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                dmd += m[i] * delta[i, c] * delta[i, c]
                dvmd += m[i] * dv[i, c] * delta[i, c]
                fnp += (f[i, c] - fpos[i, c]) * delta[i, c]
    phi0 = energy_all(forces, x, m, t1)
    rounding = 64.0 * 2.220446049250313e-16 * (abs(phi0) + abs(dvmd) + dmd)  # Psi's changes below it are noise
    xt = work.xt
    xt[:] = x
    alpha = 1.0
    for _ in range(HALVINGS):
        for i in range(x.shape[0]):
            if free[i]:
                for c in range(3):
                    xt[i, c] = x[i, c] + alpha * h * delta[i, c]
        dpsi = (alpha * dvmd + 0.5 * alpha * alpha * dmd + (energy_all(forces, xt, m, t1) - phi0)
                - h * alpha * fnp + 0.5 * h * alpha * alpha * dcd)
        if dpsi <= ARMIJO * alpha * slope or abs(dpsi) <= rounding:
            break
        alpha *= 0.5
    return alpha
