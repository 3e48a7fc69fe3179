"""Altitude springs on tetrahedra (Selle, Lentine & Fedkiw 2008, "A Mass Spring Model for
Hair Simulation", section 3), which keep implied tetrahedra from collapsing or inverting.

A tetrahedron (a, b, c, d) has 7 altitudes: 4 point-face (a point to the plane of the
opposite face) and 3 edge-edge (between the lines of two opposite edges). Each is a
signed length

    h = N . w / |N|,   N = e1 x e2,

point-face  (p; a, b, c):  e1 = b - a, e2 = c - a, w = p - a
edge-edge   (a, b; c, d):  e1 = b - a, e2 = d - c, w = c - a

and an altitude spring has energy E = 1/2 ks (h - h0)^2 with Rayleigh damping
kd dh/dt, so the force on particle i is -(ks (h - h0) + kd dh/dt) dh/dx_i.

The gradient is exact. With n = N/|N| and u = (w - h n)/|N|:
    dh/de1 = e2 x u,   dh/de2 = u x e1,   dh/dw = n,
chained through the definitions of e1, e2 and w. Its component along n is the paper's
distribution of the spring force over the face (or edges) by barycentric weights of the
closest points; the in-plane part is what makes the force the gradient of an energy, so
that it conserves momentum and angular momentum exactly. Because h is signed, a flattened
tetrahedron is pushed back out and an inverted one is pushed back through.

A term whose |N| falls below ``DEGENERATE`` |e1| |e2| (parallel edges, a needle face)
exerts nothing: its direction is undefined. The hair builder adds virtual particles so
that straight strands do not produce such terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import PARALLEL_MIN_ITEMS, njit, pnjit, prange
from .protocol import Elements, register
from .scatter import Scatter, build_adjacency, scatter

POINT_FACE, EDGE_EDGE = 0, 1
DEGENERATE = 1e-6


@njit(inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(inline="always")
def _altitude_geometry(x, kind, i0, i1, i2, i3):
    """(ok, h, g) with g the 12 gradient components dh/dx of particles i0..i3 (scalar
    arithmetic only: no temporaries in the per-term loop)."""
    if kind == POINT_FACE:  # point i0, face (i1, i2, i3)
        o, p, q, r = i1, i2, i1, i3
        w0, w1, w2 = x[i0, 0] - x[i1, 0], x[i0, 1] - x[i1, 1], x[i0, 2] - x[i1, 2]
    else:  # edge (i0, i1), edge (i2, i3)
        o, p, q, r = i0, i1, i2, i3
        w0, w1, w2 = x[i2, 0] - x[i0, 0], x[i2, 1] - x[i0, 1], x[i2, 2] - x[i0, 2]
    e0, e1, e2 = x[p, 0] - x[o, 0], x[p, 1] - x[o, 1], x[p, 2] - x[o, 2]
    f0, f1, f2 = x[r, 0] - x[q, 0], x[r, 1] - x[q, 1], x[r, 2] - x[q, 2]
    c0, c1, c2 = _cross(e0, e1, e2, f0, f1, f2)
    nlen2 = c0 * c0 + c1 * c1 + c2 * c2
    # |e x f| <= DEGENERATE |e| |f|, squared: one square root and one division per term
    if nlen2 <= DEGENERATE * DEGENERATE * ((e0 * e0 + e1 * e1 + e2 * e2) * (f0 * f0 + f1 * f1 + f2 * f2)) \
            or nlen2 == 0.0:
        return False, 0.0, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    inv = 1.0 / np.sqrt(nlen2)
    n0, n1, n2 = c0 * inv, c1 * inv, c2 * inv
    h = n0 * w0 + n1 * w1 + n2 * w2
    u0, u1, u2 = (w0 - h * n0) * inv, (w1 - h * n1) * inv, (w2 - h * n2) * inv
    a0, a1, a2 = _cross(f0, f1, f2, u0, u1, u2)  # dh/de1
    b0, b1, b2 = _cross(u0, u1, u2, e0, e1, e2)  # dh/de2
    if kind == POINT_FACE:
        return True, h, (n0, n1, n2, -a0 - b0 - n0, -a1 - b1 - n1, -a2 - b2 - n2, a0, a1, a2, b0, b1, b2)
    return True, h, (-a0 - n0, -a1 - n1, -a2 - n2, a0, a1, a2, -b0 + n0, -b1 + n1, -b2 + n2, b0, b1, b2)


@njit(inline="always")
def _altitude_term(x, v, idx, kind, rest, ks, kd, s):
    """(ok, q, g): the force on the term's particles is q * g (12 components)."""
    i0, i1, i2, i3 = idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3]
    ok, h, g = _altitude_geometry(x, kind[s], i0, i1, i2, i3)
    if not ok:
        return False, 0.0, g
    hdot = (g[0] * v[i0, 0] + g[1] * v[i0, 1] + g[2] * v[i0, 2] + g[3] * v[i1, 0] + g[4] * v[i1, 1]
            + g[5] * v[i1, 2] + g[6] * v[i2, 0] + g[7] * v[i2, 1] + g[8] * v[i2, 2] + g[9] * v[i3, 0]
            + g[10] * v[i3, 1] + g[11] * v[i3, 2])
    return True, -(ks[s] * (h - rest[s]) + kd[s] * hdot), g


@pnjit
def _altitude_pass(x, v, idx, kind, rest, ks, kd, fa):
    """fa[s] = the 12 force components of term s (parallel over terms, owner-writes)."""
    for s in prange(idx.shape[0]):
        ok, q, g = _altitude_term(x, v, idx, kind, rest, ks, kd, s)
        for c in range(12):
            fa[s, c] = q * g[c] if ok else 0.0


@pnjit
def _altitude_gather(fa, ptr, entry, f):
    """Each particle sums its entries (4 s + slot) in a fixed order (parallel over particles)."""
    for i in prange(ptr.shape[0] - 1):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        for e in range(ptr[i], ptr[i + 1]):
            s, slot = entry[e] >> 2, 3 * (entry[e] & 3)
            a0 += fa[s, slot]
            a1 += fa[s, slot + 1]
            a2 += fa[s, slot + 2]
        f[i, 0] += a0
        f[i, 1] += a1
        f[i, 2] += a2


@njit
def _altitude_forces(x, v, idx, kind, rest, ks, kd, f):
    for s in range(idx.shape[0]):
        ok, q, g = _altitude_term(x, v, idx, kind, rest, ks, kd, s)
        if not ok:
            continue
        for k in range(4):
            i = idx[s, k]
            f[i, 0] += q * g[3 * k]
            f[i, 1] += q * g[3 * k + 1]
            f[i, 2] += q * g[3 * k + 2]


@njit
def _energy(force, x, m, t):
    idx = force.idx
    e = 0.0
    for s in range(idx.shape[0]):
        ok, h, g = _altitude_geometry(x, force.kind[s], idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3])
        if ok:
            e += 0.5 * force.ks[s] * (h - force.rest[s]) ** 2
    return e


@njit
def _altitudes(x, idx, kind, out):
    for s in range(idx.shape[0]):
        ok, h, g = _altitude_geometry(x, kind[s], idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3])
        out[s] = h if ok else np.nan


@njit
def _altitude_gradients(x, idx, kind, grad):
    """grad[s, k] = dh_s / dx_{idx[s, k]} (m, 4, 3); zero for degenerate terms."""
    for s in range(idx.shape[0]):
        ok, h, g = _altitude_geometry(x, kind[s], idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3])
        for k in range(4):
            for c in range(3):
                grad[s, k, c] = g[3 * k + c]


@njit(inline="always")
def _jacobian_one(x, idx, kind, ks, kd, g, k, c, r, s):
    """Rank row r of term s: the Gauss-Newton blocks ks g g^T and kd g g^T (g = dh/dx;
    the curvature term (h - h0) d2h/dx2 is left out, which keeps them positive)."""
    ok, h, grad = _altitude_geometry(x, kind[s], idx[s, 0], idx[s, 1], idx[s, 2], idx[s, 3])
    for q in range(12):
        g[r, q] = grad[q]
    k[r] = ks[s]
    c[r] = kd[s]


@pnjit
def _jacobian_parallel(x, idx, kind, ks, kd, g, k, c, b0):
    for s in prange(idx.shape[0]):
        _jacobian_one(x, idx, kind, ks, kd, g, k, c, b0 + s, s)


class AltitudePacked(NamedTuple):
    idx: np.ndarray
    kind: np.ndarray
    rest: np.ndarray
    ks: np.ndarray
    kd: np.ndarray
    scatter: Scatter  # of the 12 force components of each term (m, 12)
    b0: int  # first rank row in the Jacobian blocks


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    """The two parallel passes when an adjacency was built; else the serial scatter."""
    sc = force.scatter
    if sc.ptr.shape[0] > 1:
        _altitude_pass(x, v, force.idx, force.kind, force.rest, force.ks, force.kd, sc.buf)
        _altitude_gather(sc.buf, sc.ptr, sc.entry, f)
    elif force.idx.shape[0] > 0:
        _altitude_forces(x, v, force.idx, force.kind, force.rest, force.ks, force.kd, f)


@njit(inline="always")
def _jacobian(force, x, v, m, t, blocks):
    g, k, c = blocks.rank_g, blocks.rank_k, blocks.rank_c
    if force.idx.shape[0] >= PARALLEL_MIN_ITEMS:
        _jacobian_parallel(x, force.idx, force.kind, force.ks, force.kd, g, k, c, force.b0)
        return
    for s in range(force.idx.shape[0]):
        _jacobian_one(x, force.idx, force.kind, force.ks, force.kd, g, k, c, force.b0 + s, s)


register(AltitudePacked, _accumulate, _energy, _jacobian)


def tetrahedron_terms(tets: np.ndarray):
    """The 7 altitude terms of each tetrahedron (k, 4): (7k, 4) indices and (7k,) kinds."""
    tets = np.asarray(tets, dtype=np.int64).reshape(-1, 4)
    a, b, c, d = tets.T
    pf = [np.stack(t, axis=1) for t in ((a, b, c, d), (b, a, c, d), (c, a, b, d), (d, a, b, c))]
    ee = [np.stack(t, axis=1) for t in ((a, b, c, d), (a, c, b, d), (a, d, b, c))]
    idx = np.stack(pf + ee, axis=1).reshape(-1, 4)
    kind = np.tile(np.array([POINT_FACE] * 4 + [EDGE_EDGE] * 3, dtype=np.int64), tets.shape[0])
    return idx, kind


@dataclass(frozen=True)
class AltitudeSprings(Elements):
    """Altitude springs.

    Attributes
    ----------
    idx : ndarray (m, 4) int64
        Point-face: (point, face a, face b, face c); edge-edge: (a, b, c, d) for edges
        (a, b) and (c, d).
    kind : ndarray (m,) int64
        ``POINT_FACE`` (0) or ``EDGE_EDGE`` (1).
    rest : ndarray (m,) float64
        Signed rest altitudes [m].
    ks : ndarray (m,) float64
        Stiffness [N/m].
    kd : ndarray (m,) float64
        Damping of the altitude's rate of change [N s/m].
    """

    idx: np.ndarray
    kind: np.ndarray
    rest: np.ndarray
    ks: np.ndarray
    kd: np.ndarray
    # CSR of (term, slot) entries per particle for the parallel two-pass kernels; empty
    # (large sets only, by size: never by thread count) selects the serial scatter
    ptr: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False, compare=False)
    entry: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False, compare=False)

    ARITY = 4
    PER_ELEMENT = ("kind", "rest", "ks", "kd")
    INTEGER = ("kind",)
    WHAT = "altitude spring"

    def __post_init__(self):
        idx = self._check_elements(signed=("rest",))
        if idx.shape[0] >= PARALLEL_MIN_ITEMS and self.ptr.shape[0] <= 1:
            ptr, entry = build_adjacency(idx, int(idx.max()) + 1)  # entries are 4 term + slot
            object.__setattr__(self, "ptr", ptr)
            object.__setattr__(self, "entry", entry)

    def blocks(self, n: int) -> dict:
        return {"rank": self.idx}

    def pack(self, offsets: dict) -> AltitudePacked:
        return AltitudePacked(self.idx, self.kind, self.rest, self.ks, self.kd,
                              scatter(self.ptr, self.entry, self.m, 12), int(offsets.get("rank", 0)))

    @classmethod
    def from_positions(cls, x, idx, kind, ks, kd, drop_degenerate=True) -> "AltitudeSprings":
        """Rest altitudes from the current positions ``x``; degenerate terms are dropped."""
        idx = np.asarray(idx, dtype=np.int64).reshape(-1, 4)
        kind = np.broadcast_to(np.asarray(kind, dtype=np.int64), (idx.shape[0],)).copy()
        h = np.empty(idx.shape[0])
        _altitudes(np.ascontiguousarray(x, dtype=np.float64), idx, kind, h)
        keep = np.isfinite(h) if drop_degenerate else np.ones(idx.shape[0], bool)
        ks = np.broadcast_to(np.asarray(ks, dtype=np.float64), (idx.shape[0],))[keep]
        kd = np.broadcast_to(np.asarray(kd, dtype=np.float64), (idx.shape[0],))[keep]
        return cls(idx[keep], kind[keep], np.nan_to_num(h[keep]), ks, kd)

    def gradients(self, x) -> np.ndarray:
        """dh/dx of every term at its four particles, (m, 4, 3)."""
        out = np.zeros((self.m, 4, 3))
        _altitude_gradients(x, self.idx, self.kind, out)
        return out

    def altitudes(self, x) -> np.ndarray:
        """Current signed altitudes (m,) [m]; nan where degenerate."""
        out = np.empty(self.m)
        _altitudes(x, self.idx, self.kind, out)
        return out
