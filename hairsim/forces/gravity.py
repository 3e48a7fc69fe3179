"""Constant gravity, f = m g (Witkin, "Forces: Gravity"). Potential E = -sum m_i g . x_i."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import PARALLEL_MIN_ITEMS, njit, pnjit, prange
from .protocol import Builtin, register


class GravityPacked(NamedTuple):
    g: np.ndarray  # (3,) [m/s^2]


@njit(inline="always")
def _add_one(i, m, g, f):
    f[i, 0] += m[i] * g[0]
    f[i, 1] += m[i] * g[1]
    f[i, 2] += m[i] * g[2]


@pnjit
def _accumulate_parallel(m, g, f):
    for i in prange(f.shape[0]):
        _add_one(i, m, g, f)


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    if f.shape[0] >= PARALLEL_MIN_ITEMS:
        _accumulate_parallel(m, force.g, f)
        return
    for i in range(f.shape[0]):
        _add_one(i, m, force.g, f)


@njit(inline="always")
def _energy(force, x, m, t):
    g = force.g
    e = 0.0
    for i in range(x.shape[0]):
        e -= m[i] * (g[0] * x[i, 0] + g[1] * x[i, 1] + g[2] * x[i, 2])
    return e


@njit(inline="always")
def _acceleration(force):
    return True, force.g[0], force.g[1], force.g[2]


register(GravityPacked, _accumulate, _energy, acceleration=_acceleration)


@dataclass(frozen=True)
class Gravity(Builtin):
    """Uniform gravitational acceleration on every particle (created ones too).

    Attributes
    ----------
    g : ndarray (3,) float64
        Acceleration [m/s^2], e.g. (0, 0, -9.81). Nailed particles receive the force
        too, without effect: their acceleration is f * inv_mass = 0.
    mass : ndarray (n,) float64 or None
        Masses [kg] for the Python-side ``accumulate`` and ``energy`` when no ``m`` is
        passed (a System always passes its State's masses).
    """

    g: np.ndarray
    mass: np.ndarray | None = None
    uniform_acceleration = True

    def __post_init__(self):
        g = np.array(self.g, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(g)):
            raise ValueError("gravity must be finite")
        object.__setattr__(self, "g", g)

    def _masses(self, x, m):
        if m is None and self.mass is not None:
            return np.ascontiguousarray(self.mass, dtype=np.float64)
        return super()._masses(x, m)

    def pack(self, offsets: dict) -> GravityPacked:
        return GravityPacked(self.g)
