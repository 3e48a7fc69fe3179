"""Viscous drag in proportion to mass, f = -k m v (Witkin, "Forces: Viscous Drag", with
the coefficient per unit mass so that it is a rate [1/s] and means the same at any mesh
resolution: a particle falls at terminal speed g / k). Dissipative: no potential. Drag of
the air on a surface or a strand is ``hairsim.forces.air``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import njit
from .protocol import Builtin, register


class DragPacked(NamedTuple):
    k_global: float  # [1/s] on every particle
    k: np.ndarray  # (n0,) [1/s] more on the first n0 particles
    b0: int  # first point row in the Jacobian blocks


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    k, n0 = force.k, force.k.shape[0]
    for i in range(v.shape[0]):
        ki = (force.k_global + (k[i] if i < n0 else 0.0)) * m[i]
        for c in range(3):
            f[i, c] -= ki * v[i, c]


@njit(inline="always")
def _jacobian(force, x, v, m, t, blocks):
    k, n0 = force.k, force.k.shape[0]
    for i in range(x.shape[0]):
        r = force.b0 + i
        blocks.point_k[r] = 0.0
        blocks.point_c[r] = (force.k_global + (k[i] if i < n0 else 0.0)) * m[i]


register(DragPacked, _accumulate, jacobian=_jacobian)


@dataclass(frozen=True)
class Drag(Builtin):
    """Mass-proportional viscous drag, f = -k m v.

    Attributes
    ----------
    k : float or ndarray (n0,) float64
        Drag rate [1/s]: a scalar acts on every particle, including ones created
        later; an array gives the first n0 particles their own coefficients.
    """

    k: object
    conservative = False

    @property
    def velocity_dependent(self) -> bool:
        return bool(self.k_global > 0 or np.any(self.k_array > 0))

    def __post_init__(self):
        k = np.asarray(self.k, dtype=np.float64)
        if np.any(k < 0) or not np.all(np.isfinite(k)):
            raise ValueError("drag coefficients must be finite and >= 0")
        object.__setattr__(self, "k", float(k) if k.ndim == 0 else np.ascontiguousarray(k.reshape(-1)))

    @classmethod
    def uniform(cls, k: float, n: int | None = None) -> "Drag":
        """The same coefficient on every particle (``n`` is accepted for symmetry, unused)."""
        return cls(float(k))

    @property
    def k_global(self) -> float:
        return self.k if isinstance(self.k, float) else 0.0

    @property
    def k_array(self) -> np.ndarray:
        return np.zeros(0) if isinstance(self.k, float) else self.k

    def blocks(self, n: int) -> dict:
        return {"point": np.arange(n, dtype=np.int64)}

    def pack(self, offsets: dict) -> DragPacked:
        return DragPacked(self.k_global, self.k_array, int(offsets.get("point", 0)))
