"""Damped springs (Witkin, "Forces: Damped Spring").

    f1 = -[ ks (|dx| - r) + kd (dv . dx) / |dx| ] dx / |dx|,   f2 = -f1,
    dx = x1 - x2,  dv = v1 - v2.

Potential: E = 1/2 ks (|dx| - r)^2 (the damping term is dissipative).

Two accumulation schemes compute the same law (``forces/scatter.py``):
``_spring_forces_scatter`` adds +f1 / -f1 to the two ends, spring by spring (serial);
``_spring_pass`` writes f1 into the spring's row of a buffer (m, 3) and ``_gather_springs``
lets every particle sum +/- the rows of its springs (both parallel, owner-writes). The
symplectic Euler loop fuses the gather with its kick-drift update (bench/throughput.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import PARALLEL_MIN_ITEMS, njit, pnjit, prange
from ..linalg.blocks import add_pair
from .protocol import Elements, register
from .scatter import Scatter, build_adjacency, scatter


@njit(inline="always")
def _spring_force(x, v, i, j, r, ks, kd):
    """Force on particle i from a spring (i, j); returns (fx, fy, fz) [N]."""
    dx0 = x[i, 0] - x[j, 0]
    dx1 = x[i, 1] - x[j, 1]
    dx2 = x[i, 2] - x[j, 2]
    length = np.sqrt(dx0 * dx0 + dx1 * dx1 + dx2 * dx2)
    if length == 0.0:
        return 0.0, 0.0, 0.0  # direction undefined; coincident particles exert nothing
    dv0 = v[i, 0] - v[j, 0]
    dv1 = v[i, 1] - v[j, 1]
    dv2 = v[i, 2] - v[j, 2]
    inv_len = 1.0 / length
    s = -(ks * (length - r) + kd * (dv0 * dx0 + dv1 * dx1 + dv2 * dx2) * inv_len) * inv_len
    return s * dx0, s * dx1, s * dx2


@njit
def _spring_forces_scatter(x, v, first, second, rest, ks, kd, f):
    for s in range(first.shape[0]):
        i = first[s]
        j = second[s]
        f0, f1, f2 = _spring_force(x, v, i, j, rest[s], ks[s], kd[s])
        add_pair(f, i, j, f0, f1, f2)


@pnjit
def _spring_pass(x, v, first, second, rest, ks, kd, fs):
    """fs[s] = force on first[s] from spring s, for every spring (parallel over springs)."""
    for s in prange(first.shape[0]):
        f0, f1, f2 = _spring_force(x, v, first[s], second[s], rest[s], ks[s], kd[s])
        fs[s, 0] = f0
        fs[s, 1] = f1
        fs[s, 2] = f2


@njit(inline="always")
def _gathered_force(i, fs, ptr, edge):
    """Sum over particle i's springs of +fs (first end) or -fs (second end)."""
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    for e in range(ptr[i], ptr[i + 1]):
        q = edge[e]
        s = q >> 1
        if q & 1:
            a0 -= fs[s, 0]
            a1 -= fs[s, 1]
            a2 -= fs[s, 2]
        else:
            a0 += fs[s, 0]
            a1 += fs[s, 1]
            a2 += fs[s, 2]
    return a0, a1, a2


@pnjit
def _gather_springs(fs, ptr, edge, f):
    for i in prange(ptr.shape[0] - 1):
        a0, a1, a2 = _gathered_force(i, fs, ptr, edge)
        f[i, 0] += a0
        f[i, 1] += a1
        f[i, 2] += a2


@njit
def _accumulate_springs(x, v, first, second, rest, ks, kd, sc, f):
    """Add all spring forces into f. With an adjacency (large systems) run the parallel
    spring pass into the scatter's buffer, then the owner-computes gather into ``f``."""
    if first.shape[0] == 0:
        return
    if sc.ptr.shape[0] > 1:
        _spring_pass(x, v, first, second, rest, ks, kd, sc.buf)
        _gather_springs(sc.buf, sc.ptr, sc.entry, f)
    else:
        _spring_forces_scatter(x, v, first, second, rest, ks, kd, f)


@njit
def _energy(force, x, m, t):
    e = 0.0
    for s in range(force.first.shape[0]):
        i = force.first[s]
        j = force.second[s]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        stretch = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - force.rest[s]
        e += 0.5 * force.ks[s] * stretch * stretch
    return e


@pnjit
def _gather_kick_drift(x, v, f, use_f, a0, a1, a2, mass, fs, ptr, edge, inv_mass, h):
    """Symplectic Euler fused with the owner-computes gather: a_i = m_i a + (f_i if use_f)
    + the particle's springs, then kick and drift, in one pass over the particles."""
    n_adj = ptr.shape[0] - 1
    for i in prange(x.shape[0]):
        b0 = mass[i] * a0
        b1 = mass[i] * a1
        b2 = mass[i] * a2
        if use_f:
            b0 += f[i, 0]
            b1 += f[i, 1]
            b2 += f[i, 2]
        if i < n_adj:
            s0, s1, s2 = _gathered_force(i, fs, ptr, edge)
            b0 += s0
            b1 += s1
            b2 += s2
        w = h * inv_mass[i]
        v[i, 0] += w * b0
        v[i, 1] += w * b1
        v[i, 2] += w * b2
        x[i, 0] += h * v[i, 0]
        x[i, 1] += h * v[i, 1]
        x[i, 2] += h * v[i, 2]


@njit(inline="always")
def _jacobian_one(x, first, second, rest, ks, kd, d, k, kx, c, r, s):
    """Pair row r of spring s: K = ks [d d^T + max(0, 1 - r/L) (I - d d^T)], C = kd d d^T.
    The transverse term is clamped at 0, so a compressed spring adds no negative
    stiffness and the system matrix stays positive definite (Choi & Ko 2002)."""
    i, j = first[s], second[s]
    d0, d1, d2 = x[i, 0] - x[j, 0], x[i, 1] - x[j, 1], x[i, 2] - x[j, 2]
    length = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    k[r] = ks[s]
    c[r] = kd[s]
    if length > 0.0:
        d[r, 0], d[r, 1], d[r, 2] = d0 / length, d1 / length, d2 / length
        kx[r] = ks[s] * max(0.0, 1.0 - rest[s] / length)
    else:
        d[r, 0] = d[r, 1] = d[r, 2] = 0.0
        kx[r] = 0.0


@pnjit
def _jacobian_parallel(x, first, second, rest, ks, kd, d, k, kx, c, b0):
    for s in prange(first.shape[0]):
        _jacobian_one(x, first, second, rest, ks, kd, d, k, kx, c, b0 + s, s)


class SpringsPacked(NamedTuple):
    first: np.ndarray
    second: np.ndarray
    rest: np.ndarray
    ks: np.ndarray
    kd: np.ndarray
    scatter: Scatter  # of the force on the first end (m, 3)
    b0: int  # first pair row in the Jacobian blocks


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    if force.first.shape[0] == 0:
        return  # (the attached springs of most runs): no call at all
    _accumulate_springs(x, v, force.first, force.second, force.rest, force.ks, force.kd, force.scatter, f)


@njit(inline="always")
def _jacobian(force, x, v, m, t, blocks):
    d, k, kx, c = blocks.pair_d, blocks.pair_k, blocks.pair_kx, blocks.pair_c
    if force.first.shape[0] >= PARALLEL_MIN_ITEMS:
        _jacobian_parallel(x, force.first, force.second, force.rest, force.ks, force.kd, d, k, kx, c, force.b0)
        return
    for s in range(force.first.shape[0]):
        _jacobian_one(x, force.first, force.second, force.rest, force.ks, force.kd, d, k, kx, c, force.b0 + s, s)


@njit(inline="always")
def _fused(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h):
    sc = force.scatter
    _spring_pass(x, v, force.first, force.second, force.rest, force.ks, force.kd, sc.buf)
    _gather_kick_drift(x, v, f, use_f, a0, a1, a2, m, sc.buf, sc.ptr, sc.entry, inv_mass, h)


register(SpringsPacked, _accumulate, _energy, _jacobian, fused_kick_drift=_fused)


def _empty_index():
    return np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class Springs(Elements):
    """Damped springs between particle pairs.

    Attributes
    ----------
    idx : ndarray (m, 2) int64
        Particle indices of the two ends.
    rest : ndarray (m,) float64
        Rest lengths [m].
    ks : ndarray (m,) float64
        Stiffness [N/m].
    kd : ndarray (m,) float64
        Damping along the spring [N s/m].
    kernel : {"auto", "serial", "parallel"}
        "auto" picks the parallel two-pass kernels from ``PARALLEL_MIN_ITEMS`` springs
        on; the choice depends on size only, so results never depend on thread count.
    """

    idx: np.ndarray
    rest: np.ndarray
    ks: np.ndarray
    kd: np.ndarray
    kernel: str = "auto"
    # Contiguous copies of idx[:, 0] and idx[:, 1], which the kernels stream through.
    first: np.ndarray = field(default_factory=_empty_index, repr=False, compare=False)
    second: np.ndarray = field(default_factory=_empty_index, repr=False, compare=False)
    # CSR adjacency for the parallel two-pass kernels; empty selects the serial scatter.
    ptr: np.ndarray = field(default_factory=_empty_index, repr=False, compare=False)
    edge: np.ndarray = field(default_factory=_empty_index, repr=False, compare=False)
    WHAT = "spring"

    def __post_init__(self):
        idx = self._check_elements()
        m = idx.shape[0]
        if m and idx.min() < 0:
            raise ValueError("spring indices must be >= 0")
        if m and np.any(idx[:, 0] == idx[:, 1]):
            raise ValueError("a spring must join two different particles")
        object.__setattr__(self, "first", idx[:, 0].copy())
        object.__setattr__(self, "second", idx[:, 1].copy())
        if self.kernel not in ("auto", "serial", "parallel"):
            raise ValueError(f"spring kernel must be auto, serial or parallel, got {self.kernel!r}")
        parallel = self.kernel == "parallel" or (self.kernel == "auto" and m >= PARALLEL_MIN_ITEMS)
        if m and parallel and self.ptr.shape[0] <= 1:
            ptr, edge = build_adjacency(idx, int(idx.max()) + 1)
            object.__setattr__(self, "ptr", ptr)
            object.__setattr__(self, "edge", edge)

    @classmethod
    def from_positions(cls, x, idx, ks, kd, rest=None, kernel="auto") -> "Springs":
        """Springs whose rest lengths default to the current distances in ``x`` (n, 3)."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1, 2)
        if rest is None:
            rest = np.linalg.norm(x[idx[:, 0]] - x[idx[:, 1]], axis=1)
        return cls(idx, rest, ks, kd, kernel)

    @property
    def fuses(self) -> bool:
        return self.ptr.shape[0] > 1

    @classmethod
    def empty(cls) -> "Springs":
        return cls(np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0), np.zeros(0))

    def blocks(self, n: int) -> dict:
        return {"pair": self.idx}

    def pack(self, offsets: dict) -> SpringsPacked:
        return SpringsPacked(self.first, self.second, self.rest, self.ks, self.kd,
                             scatter(self.ptr, self.edge, self.m, 3), int(offsets.get("pair", 0)))

    def strain(self, x) -> np.ndarray:
        """Relative stretch (|dx| - r) / r per spring (m,); 0 where r == 0."""
        length = np.linalg.norm(x[self.idx[:, 0]] - x[self.idx[:, 1]], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.rest > 0, (length - self.rest) / np.where(self.rest > 0, self.rest, 1.0), 0.0)
