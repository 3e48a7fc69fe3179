"""Damped springs (Witkin, "Forces: Damped Spring").

    f1 = -[ ks (|dx| - r) + kd (dv . dx) / |dx| ] dx / |dx|,   f2 = -f1,
    dx = x1 - x2,  dv = v1 - v2.

Potential: E = 1/2 ks (|dx| - r)^2 (the damping term is dissipative).

Two accumulation schemes compute the same law:

* ``_spring_forces_scatter`` evaluates each spring once and adds +f1 / -f1 to its two
  ends, in spring order. Serial; best for small systems (no thread wake-up).
* two passes, both parallel and owner-writes: ``_spring_pass`` evaluates each spring
  once into its own row of a per-spring buffer ``fs`` (m, 3); ``_gather_springs`` then
  lets every particle sum +/- the rows of its springs, listed in a CSR adjacency in
  increasing spring order. No two threads ever write the same memory and every sum has
  a fixed order, so the result is bit-identical at any thread count. The symplectic
  Euler loop fuses the gather with its kick-drift update (bench/throughput.py).

Which one runs depends only on the number of springs (``PARALLEL_MIN_ITEMS``), never on
the number of threads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import PARALLEL_MIN_ITEMS, njit, pnjit, prange
from .protocol import Builtin, register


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
        f[i, 0] += f0
        f[i, 1] += f1
        f[i, 2] += f2
        f[j, 0] -= f0
        f[j, 1] -= f1
        f[j, 2] -= f2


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
def _accumulate_springs(x, v, first, second, rest, ks, kd, ptr, edge, fs, f):
    """Add all spring forces into f. With an adjacency (large systems) run the parallel
    spring pass into ``fs``, then the owner-computes gather into ``f``."""
    if first.shape[0] == 0:
        return
    if ptr.shape[0] > 1:
        _spring_pass(x, v, first, second, rest, ks, kd, fs)
        _gather_springs(fs, ptr, edge, f)
    else:
        _spring_forces_scatter(x, v, first, second, rest, ks, kd, f)


@njit
def _spring_energy(x, first, second, rest, ks):
    e = 0.0
    for s in range(first.shape[0]):
        i = first[s]
        j = second[s]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        stretch = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rest[s]
        e += 0.5 * ks[s] * stretch * stretch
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
    ptr: np.ndarray
    edge: np.ndarray
    fs: np.ndarray  # (m, 3) or (0, 3) scratch of the two-pass kernels
    b0: int  # first pair row in the Jacobian blocks


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    if force.first.shape[0] == 0:
        return  # (the attached springs of most runs): no call at all
    _accumulate_springs(x, v, force.first, force.second, force.rest, force.ks, force.kd, force.ptr, force.edge,
                        force.fs, f)


@njit(inline="always")
def _energy(force, x, m, t):
    return _spring_energy(x, force.first, force.second, force.rest, force.ks)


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
    _spring_pass(x, v, force.first, force.second, force.rest, force.ks, force.kd, force.fs)
    _gather_kick_drift(x, v, f, use_f, a0, a1, a2, m, force.fs, force.ptr, force.edge, inv_mass, h)


register(SpringsPacked, _accumulate, _energy, _jacobian, fused_kick_drift=_fused)


def build_adjacency(idx: np.ndarray, n: int):
    """CSR adjacency of elements per particle, for ``n`` particles and ``idx`` (m, k).

    Returns ``ptr`` (n+1,) int64 and ``edge`` (k m,) int64, where particle i's entries are
    ``edge[ptr[i]:ptr[i+1]]``, each encoded as k e + slot (springs: k = 2, slot 0 when i is
    the spring's first particle; altitude terms: k = 4), in increasing element order.
    """
    ends = idx.reshape(-1)
    edge = np.argsort(ends, kind="stable").astype(np.int64)
    ptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ends, minlength=n), out=ptr[1:])
    return ptr, edge


def _empty_index():
    return np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class Springs(Builtin):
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

    def __post_init__(self):
        idx = np.ascontiguousarray(self.idx, dtype=np.int64).reshape(-1, 2)
        m = idx.shape[0]
        arrays = {}
        for name in ("rest", "ks", "kd"):
            a = np.ascontiguousarray(np.broadcast_to(np.asarray(getattr(self, name), dtype=np.float64), (m,)))
            if not np.all(np.isfinite(a)) or np.any(a < 0):
                raise ValueError(f"spring {name} must be finite and >= 0")
            arrays[name] = a.copy()
        if m and idx.min() < 0:
            raise ValueError("spring indices must be >= 0")
        if m and np.any(idx[:, 0] == idx[:, 1]):
            raise ValueError("a spring must join two different particles")
        object.__setattr__(self, "idx", idx)
        object.__setattr__(self, "first", idx[:, 0].copy())
        object.__setattr__(self, "second", idx[:, 1].copy())
        for name, a in arrays.items():
            object.__setattr__(self, name, a)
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

    @classmethod
    def concatenate(cls, parts) -> "Springs":
        parts = list(parts)
        return cls(
            np.concatenate([p.idx for p in parts]).reshape(-1, 2),
            np.concatenate([p.rest for p in parts]),
            np.concatenate([p.ks for p in parts]),
            np.concatenate([p.kd for p in parts]),
        )

    @property
    def m(self) -> int:
        return self.idx.shape[0]

    @property
    def velocity_dependent(self) -> bool:
        return bool(np.any(self.kd > 0))

    @property
    def active(self) -> bool:
        return self.m > 0

    @property
    def fuses(self) -> bool:
        return self.ptr.shape[0] > 1

    @classmethod
    def empty(cls) -> "Springs":
        return cls(np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0), np.zeros(0))

    def blocks(self, n: int) -> dict:
        return {"pair": self.idx}

    def pack(self, offsets: dict) -> SpringsPacked:
        fs = np.empty((self.m if self.ptr.shape[0] > 1 else 0, 3))
        return SpringsPacked(self.first, self.second, self.rest, self.ks, self.kd, self.ptr, self.edge, fs,
                             int(offsets.get("pair", 0)))

    def strain(self, x) -> np.ndarray:
        """Relative stretch (|dx| - r) / r per spring (m,); 0 where r == 0."""
        length = np.linalg.norm(x[self.idx[:, 0]] - x[self.idx[:, 1]], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.rest > 0, (length - self.rest) / np.where(self.rest > 0, self.rest, 1.0), 0.0)
