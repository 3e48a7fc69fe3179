"""Volume springs: each tetrahedron resists the change of its volume, so a soft solid has
the Poisson ratio it is given (a network of central springs alone is stuck at 1/4).

Per tetrahedron (a, b, c, d) of rest volume V0 > 0 and current volume
V = (b - a) . ((c - a) x (d - a)) / 6 (positive while it keeps its orientation):

    U = k / (2 V0) (V - V0)^2,   f = -(k (V - V0) + c dV/dt) / V0 * dV/dx.

For small strain V / V0 - 1 = tr(eps), so U / V0 = k/2 tr(eps)^2: a pure bulk term that
adds k to Lame's lambda and leaves mu alone. ``hairsim.mesh.volume`` sets k = lambda - mu
from Young's modulus and Poisson's ratio, on top of the edge springs' mu = lambda
(Teschner et al. 2004 use the same volume energy per tetrahedron; like linear tetrahedral
finite elements, one constraint per tetrahedron stiffens near-incompressible bodies).
The damping c = beta k is Rayleigh's, on the rate of change of the volume.

Jacobian: one rank row per tetrahedron, K = k / V0 g g^T and C = c / V0 g g^T with
g = dV/dx over its four particles (Gauss-Newton: the (V - V0) d2V/dx2 term is left out,
which keeps K positive and is exact at rest), written as the blocks' dimensionless
g' = g / V0^(2/3) and stiffness k V0^(1/3) [N/m]. Serial scatter: the volumes are few
beside the springs that share their particles.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import njit
from .protocol import Elements, register


class VolumePacked(NamedTuple):
    idx: np.ndarray  # (T, 4)
    rest: np.ndarray  # (T,) V0 [m^3]
    k: np.ndarray  # (T,) [Pa]
    c: np.ndarray  # (T,) [Pa s]
    unit: np.ndarray  # (T,) V0^(-2/3) [1/m^2]: makes the Jacobian's g dimensionless
    b0: int  # first rank row in the Jacobian blocks


@njit(inline="always")
def _volume_gradient(x, a, b, c, d, g):
    """V; writes dV/dx at the four corners into g (12,), corner a's gradient first."""
    e1 = (x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2])
    e2 = (x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2])
    e3 = (x[d, 0] - x[a, 0], x[d, 1] - x[a, 1], x[d, 2] - x[a, 2])
    g[3] = (e2[1] * e3[2] - e2[2] * e3[1]) / 6.0  # d V / d x_b = (e2 x e3) / 6
    g[4] = (e2[2] * e3[0] - e2[0] * e3[2]) / 6.0
    g[5] = (e2[0] * e3[1] - e2[1] * e3[0]) / 6.0
    g[6] = (e3[1] * e1[2] - e3[2] * e1[1]) / 6.0  # d V / d x_c = (e3 x e1) / 6
    g[7] = (e3[2] * e1[0] - e3[0] * e1[2]) / 6.0
    g[8] = (e3[0] * e1[1] - e3[1] * e1[0]) / 6.0
    g[9] = (e1[1] * e2[2] - e1[2] * e2[1]) / 6.0  # d V / d x_d = (e1 x e2) / 6
    g[10] = (e1[2] * e2[0] - e1[0] * e2[2]) / 6.0
    g[11] = (e1[0] * e2[1] - e1[1] * e2[0]) / 6.0
    for q in range(3):
        g[q] = -(g[3 + q] + g[6 + q] + g[9 + q])
    return e1[0] * g[3] + e1[1] * g[4] + e1[2] * g[5]


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    idx = force.idx
    g = np.empty(12)
    for s in range(idx.shape[0]):
        vol = _volume_gradient(x, idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3], g)
        rate = 0.0
        for k in range(4):
            i = idx[s, k]
            rate += g[3 * k] * v[i, 0] + g[3 * k + 1] * v[i, 1] + g[3 * k + 2] * v[i, 2]
        w = (force.k[s] * (vol - force.rest[s]) + force.c[s] * rate) / force.rest[s]
        for k in range(4):
            i = idx[s, k]
            f[i, 0] -= w * g[3 * k]
            f[i, 1] -= w * g[3 * k + 1]
            f[i, 2] -= w * g[3 * k + 2]


@njit(inline="always")
def _energy(force, x, m, t):
    idx = force.idx
    g = np.empty(12)
    e = 0.0
    for s in range(idx.shape[0]):
        vol = _volume_gradient(x, idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3], g)
        e += 0.5 * force.k[s] * (vol - force.rest[s]) ** 2 / force.rest[s]
    return e


@njit(inline="always")
def _jacobian(force, x, v, m, t, blocks):
    idx = force.idx
    g = np.empty(12)
    for s in range(idx.shape[0]):
        _volume_gradient(x, idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3], g)
        r = force.b0 + s
        u = force.unit[s]
        for q in range(12):
            blocks.rank_g[r, q] = g[q] * u
        w = 1.0 / (force.rest[s] * u * u)  # k / V0 g g^T = (k V0^(1/3)) g' g'^T, in N/m
        blocks.rank_k[r] = force.k[s] * w
        blocks.rank_c[r] = force.c[s] * w


register(VolumePacked, _accumulate, _energy, _jacobian)


def signed_volumes(x: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed volumes (T,) [m^3] of the tetrahedra (a, b, c, d) at positions x."""
    a, b, c, d = (x[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


@dataclass(frozen=True)
class VolumeSprings(Elements):
    """Tetrahedra that resist the change of their volume.

    Attributes
    ----------
    idx : ndarray (T, 4) int64
        Corners, ordered so that the rest volume is positive (``from_positions`` orders them).
    rest : ndarray (T,) float64
        Rest volumes V0 [m^3], > 0.
    k : ndarray (T,) float64
        Bulk stiffness [Pa] (added to Lame's lambda), >= 0.
    c : ndarray (T,) float64
        Damping of the volume's rate of change [Pa s], >= 0.
    """

    idx: np.ndarray
    rest: np.ndarray
    k: np.ndarray
    c: np.ndarray
    label = "volume springs"  # what ``Body.counts`` calls them
    ARITY = 4
    PER_ELEMENT = ("rest", "k", "c")
    DAMPING = "c"
    WHAT = "volume spring"

    def __post_init__(self):
        self._check_elements(positive=("rest",))

    def blocks(self, n: int) -> dict:
        return {"rank": self.idx}

    def pack(self, offsets: dict) -> VolumePacked:
        return VolumePacked(self.idx, self.rest, self.k, self.c, self.rest ** (-2.0 / 3.0), int(offsets.get("rank", 0)))

    def reindexed(self, g: np.ndarray) -> "VolumeSprings":
        """The same volumes on particles renumbered by ``g`` (local -> global)."""
        return VolumeSprings(g[self.idx], self.rest, self.k, self.c)

    @classmethod
    def from_positions(cls, x, tets, k, c) -> "VolumeSprings":
        """Rest volumes from ``x``; each tetrahedron's corners reordered to positive volume."""
        tets = np.array(tets, dtype=np.int64).reshape(-1, 4)
        vol = signed_volumes(np.asarray(x, dtype=np.float64), tets)
        flip = vol < 0
        tets[flip, 2], tets[flip, 3] = tets[flip, 3], tets[flip, 2].copy()
        return cls(tets, np.abs(vol), k, c)

    def volumes(self, x) -> np.ndarray:
        """Current signed volumes (T,) [m^3]."""
        return signed_volumes(np.asarray(x, dtype=np.float64), self.idx)
