"""Explicit Runge-Kutta methods, one kernel driven by a Butcher tableau.

Source: A. Witkin and D. Baraff, "Physically Based Modeling", SIGGRAPH course notes,
"Differential Equation Basics" (Euler, midpoint, fourth-order Runge-Kutta); the tableau
form as in Hairer, Norsett & Wanner, "Solving Ordinary Differential Equations I", II.1.

Stage i evaluates the derivative [v, f/m] at y + h sum_j a_ij k_j and time t + c_i h; the
step is y <- y + (h / den) sum_i num_i k_i with b = num / den (kept as integers over a
denominator so that RK4's update is exactly y + h/6 (k1 + 2 k2 + 2 k3 + k4)).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import njit
from ..model import total_force
from .protocol import register


class Tableau(NamedTuple):
    a: np.ndarray  # (s, s) strictly lower triangular
    c: np.ndarray  # (s,)
    num: np.ndarray  # (s,) weights b = num / den
    den: float


class RKWork(NamedTuple):
    kx: np.ndarray  # (s, n, 3) stage velocities
    kv: np.ndarray  # (s, n, 3) stage accelerations
    tx: np.ndarray  # (n, 3) stage point
    tv: np.ndarray
    f: np.ndarray  # (n, 3) force accumulator


@njit
def _stage_point(tab, work, x, v, h, i):
    """(tx, tv) = y + h sum_j a_ij k_j (the coefficient a_ij h first, as written by hand)."""
    tx, tv = work.tx, work.tv
    tx[:] = x
    tv[:] = v
    for j in range(i):
        a = tab.a[i, j]
        if a == 0.0:
            continue
        ah = a * h
        for p in range(x.shape[0]):
            for q in range(3):
                tx[p, q] = tx[p, q] + ah * work.kx[j, p, q]
                tv[p, q] = tv[p, q] + ah * work.kv[j, p, q]


@njit(inline="always")
def _step(tab, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    s = tab.c.shape[0]
    n = x.shape[0]
    for i in range(s):
        if i == 0:
            px, pv = x, v
        else:
            _stage_point(tab, work, x, v, h, i)
            px, pv = work.tx, work.tv
        total_force(forces, colliders, flags, px, pv, m, inv_mass, t + tab.c[i] * h, work.f)
        for p in range(n):
            for q in range(3):
                work.kx[i, p, q] = pv[p, q]
                work.kv[i, p, q] = work.f[p, q] * inv_mass[p]
    w = h / tab.den
    for p in range(n):
        for q in range(3):
            ax = 0.0
            av = 0.0
            first = True
            for i in range(s):
                b = tab.num[i]
                if b == 0.0:
                    continue
                if first:
                    ax, av, first = b * work.kx[i, p, q], b * work.kv[i, p, q], False
                else:
                    ax += b * work.kx[i, p, q]
                    av += b * work.kv[i, p, q]
            x[p, q] += w * ax
            v[p, q] += w * av


register(Tableau, _step)


class RungeKutta:
    """An explicit Runge-Kutta method given by its tableau; sees only the derivative
    [v, f/m] (Witkin's solver interface)."""

    explicit = True
    source = "Witkin & Baraff, SIGGRAPH course notes, Differential Equation Basics"
    a: list
    c: list
    num: list
    den: float

    def pack(self, model, n: int) -> Tableau:
        return Tableau(np.array(self.a, dtype=np.float64), np.array(self.c, dtype=np.float64),
                       np.array(self.num, dtype=np.float64), float(self.den))

    def workspace(self, model, n: int) -> RKWork:
        s = len(self.c)
        return RKWork(np.empty((s, n, 3)), np.empty((s, n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)))

    def amplification(self, h: float, lam: float, gamma: float) -> np.ndarray:
        """The step's 2 x 2 matrix on x'' = -lam x - gamma x': the stability polynomial
        sum_k (hA)^k b^T A^(k-1) 1 ... evaluated by running the tableau on the matrix."""
        jac = np.array([[0.0, 1.0], [-lam, -gamma]])
        a, b = np.array(self.a, dtype=float), np.array(self.num, dtype=float) / self.den
        stages = []
        for i in range(len(self.c)):
            point = np.eye(2) + h * sum((a[i, j] * stages[j] for j in range(i)), np.zeros((2, 2)))
            stages.append(jac @ point)
        return np.eye(2) + h * sum(bi * k for bi, k in zip(b, stages))


class ExplicitEuler(RungeKutta):
    """Forward Euler, Witkin's ``EulerStep``: y <- y + h f(y, t). Order 1.

    Unconditionally unstable for undamped oscillators (energy grows by (1 + w^2 h^2) per
    step); kept as the textbook baseline."""

    name, order = "explicit_euler", 1
    a, c, num, den = [[0.0]], [0.0], [1.0], 1.0


class Midpoint(RungeKutta):
    """Explicit midpoint (second-order Runge-Kutta). Order 2."""

    name, order = "midpoint", 2
    a, c, num, den = [[0.0, 0.0], [0.5, 0.0]], [0.0, 0.5], [0.0, 1.0], 1.0


class RK4(RungeKutta):
    """Classic fourth-order Runge-Kutta. Order 4."""

    name, order = "rk4", 4
    a = [[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]
    c, num, den = [0.0, 0.5, 0.5, 1.0], [1.0, 2.0, 2.0, 1.0], 6.0
