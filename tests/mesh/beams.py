"""Reference solutions for cantilevers under their own weight: Euler-Bernoulli's small
deflection and the planar elastica (large deflection), computed here independently of
hairsim."""

from __future__ import annotations

import numpy as np


def euler_bernoulli_tip(w, length, stiffness):
    """Tip droop [m] of a clamped beam under a uniform load w [N/m]: w L^4 / (8 EI)."""
    return w * length ** 4 / (8.0 * stiffness)


def _shoot(kappa0, w, length, stiffness, steps):
    """Integrate EI theta'' = -w (L - s) cos(theta), theta(0) = 0, theta'(0) = kappa0 by
    RK4; return theta'(L) and the tip (x, z)."""
    h = length / steps

    def rhs(s, y):
        theta, k, x, z = y
        return np.array([k, -w * (length - s) * np.cos(theta) / stiffness, np.cos(theta), -np.sin(theta)])

    y = np.array([0.0, kappa0, 0.0, 0.0])
    for i in range(steps):
        s = i * h
        k1 = rhs(s, y)
        k2 = rhs(s + h / 2, y + h / 2 * k1)
        k3 = rhs(s + h / 2, y + h / 2 * k2)
        k4 = rhs(s + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[1], y[2], y[3]


def elastica_tip(w, length, stiffness, steps=4000):
    """Tip (x, z) [m] of a cantilever clamped horizontally at the origin and bent by its
    weight w [N/m] along -z (the planar elastica), by shooting on theta'(0)."""
    lo, hi = 0.0, w * length ** 2 / (2.0 * stiffness)  # the linear theory bounds the root curvature above
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        end, _, _ = _shoot(mid, w, length, stiffness, steps // 8)
        lo, hi = (mid, hi) if end < 0 else (lo, mid)
    _, x, z = _shoot(0.5 * (lo + hi), w, length, stiffness, steps)
    return np.array([x, z])
