"""Stable step estimates for the explicit integrators.

The stiffest mode of a mass-spring system behaves like x'' = -lam x - gamma x', where
lam = lambda_max(M^-1 K) and gamma = lambda_max(M^-1 C) over the free particles, K and C
the stiffness and damping blocks every force writes (``linalg.blocks``), found by power
iteration. An explicit integrator is stable at step h when the spectral radius of its
2 x 2 amplification matrix for that scalar ODE (each integrator states its own) is <= 1;
the largest such h is found by bisection.

For symplectic Euler with C = (kd/ks) K this reproduces the closed form
lam h^2 + 2 gamma h < 4 of shared/bench-cloth-problem.md:
h_crit = -a + sqrt(a^2 + 4/lam), a = kd/ks.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit
from .forces.protocol import jacobian_all
from .integrators import INTEGRATORS
from .linalg.blocks import apply


@njit
def _power_max(blocks, m, s, free, hk, hd, w, iterations):
    """lambda_max of the symmetric S (hd C + hk K) S, S = M^-1/2 on free particles, by
    power iteration from w (n, 3)."""
    aw = np.empty_like(w)
    sw = np.empty_like(w)
    lam = 0.0
    for _ in range(iterations):
        norm = np.sqrt(np.sum(w * w))
        if norm == 0.0:
            return 0.0
        w /= norm
        for i in range(w.shape[0]):
            for c in range(3):
                sw[i, c] = s[i] * w[i, c]
        apply(blocks, m, False, hk, hd, sw, aw)
        lam = 0.0
        for i in range(w.shape[0]):
            for c in range(3):
                aw[i, c] = s[i] * aw[i, c] if free[i] else 0.0
                lam += w[i, c] * aw[i, c]
        w[:] = aw
    return lam


@njit
def _jacobian(model, x, v, m, t):
    jacobian_all(model.forces, x, v, m, t, model.blocks)


def stiffest_mode(system, iterations: int = 60, seed: int = 0):
    """(lam, gamma) [1/s^2, 1/s] of the system at its current state; (0, 0) when nothing
    is free.

    Pairing the largest stiffness with the largest damping rate is conservative: a
    damping-dominated mode limits explicit steps even when it is not the stiffest one.
    With damping proportional to stiffness (C = a K, the benchmark cloth) both maxima
    belong to the same mode and the estimate is exact."""
    state = system.state
    free = state.inv_mass > 0
    if not free.any():
        return 0.0, 0.0
    packed = system.packed
    _jacobian(packed, state.x, state.v, state.mass, state.t)
    s = np.where(free, 1.0 / np.sqrt(state.mass), 0.0)
    rng = np.random.default_rng(seed)
    lam = _power_max(packed.blocks, state.mass, s, free, 1.0, 0.0, rng.standard_normal(state.x.shape) *
                     free[:, None], iterations)
    rng = np.random.default_rng(seed + 1)
    gamma = _power_max(packed.blocks, state.mass, s, free, 0.0, 1.0, rng.standard_normal(state.x.shape) *
                       free[:, None], iterations)
    return float(lam), float(gamma)


def amplification(name: str, h: float, lam: float, gamma: float) -> np.ndarray:
    """The 2 x 2 matrix mapping (x, v) over one step of ``name`` for x'' = -lam x - gamma x'."""
    cls = INTEGRATORS.get(name)
    if cls is None or not hasattr(cls, "amplification"):
        raise ValueError(f"no amplification matrix for integrator {name!r}")
    return cls().amplification(h, lam, gamma)


def critical_dt(name: str, lam: float, gamma: float) -> float:
    """Largest h with spectral radius <= 1 (+1e-14 for rounding); inf if every h is stable.

    A zero stiffness (lam) or damping rate (gamma) bounds nothing: the search runs on the
    shorter of the nonzero time scales 1/sqrt(lam) and 1/gamma, so a mode with a vanishing
    stiffness is bounded by its damping (about 2/gamma), and one with neither by nothing
    (inf). 0.0 when even 1e-3 of that scale is unstable: explicit Euler and midpoint on an
    undamped spring, or on one so lightly damped that explicit Euler's bound gamma/lam is
    below it (gamma < 1e-3 sqrt(lam))."""
    lam, gamma = max(float(lam), 0.0), max(float(gamma), 0.0)
    if lam == 0 and gamma == 0:
        return np.inf

    def stable(h):
        return np.max(np.abs(np.linalg.eigvals(amplification(name, h, lam, gamma)))) <= 1.0 + 1e-14

    scale = min(1.0 / np.sqrt(lam) if lam > 0 else np.inf, 1.0 / gamma if gamma > 0 else np.inf)
    lo, hi = 1e-3 * scale, 8.0 * scale
    if stable(hi):
        return np.inf
    if not stable(lo):
        return 0.0  # unstable at any step for this mode (explicit Euler, midpoint undamped)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def estimate_dt(system, integrator: str, safety: float = 0.9) -> float:
    """Largest stable substep [s] for an explicit ``integrator`` on ``system`` at its
    current state, times ``safety``. 0.0 where the integrator has no stable step for the
    stiffest mode (explicit Euler and midpoint on an undamped spring); inf when nothing
    bounds the step (no stiffness and no damping), and for the implicit integrators."""
    name = integrator if isinstance(integrator, str) else integrator.name
    if not INTEGRATORS[name].explicit:
        return np.inf  # unconditionally stable for the linearised system
    lam, gamma = stiffest_mode(system)
    return safety * critical_dt(name, lam, gamma)
