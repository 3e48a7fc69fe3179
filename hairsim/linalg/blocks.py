"""The forces' Jacobians as element blocks, and the products a solver needs of them.

Each force describes its stiffness K = -df/dx (projected to be positive semi-definite)
and its damping C = -df/dv as elements of three kinds, writing its own rows (a force
owns rows ``[b0, b0 + m)`` of its kind, assigned when the model is packed):

* point ``(i; k, c)``: k I and c I on the diagonal block (i, i): drag, mouse springs;
* pair ``(i, j; d, k, kx, c)``: a central pair along the unit vector d,
  B = k d d^T + kx (I - d d^T) for K and c d d^T for C, added at (i, i) and (j, j) and
  subtracted at (i, j) and (j, i): damped springs;
* rank ``(a, b, p, q; g, k, c)``: k g g^T and c g g^T over the 12 coordinates of four
  particles: altitude springs (Gauss-Newton), hinges.

A solver combines them as A = M + hd C + hk K. Everything below sees only these arrays,
never a force: the matrix-vector product, the diagonal (Jacobi), the band preconditioner
(``linalg.band``), the dense matrix the tests compare against finite differences, and the
stable-step power iteration (``hairsim.stability``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import njit, pnjit, prange

POINT, PAIR, RANK = "point", "pair", "rank"
KINDS = (POINT, PAIR, RANK)
ARITY = {POINT: 1, PAIR: 2, RANK: 4}


class Blocks(NamedTuple):
    """Element blocks of every force (see the module docstring); units N/m (k, kx) and
    N s/m (c), per unit of the element's measure (g is dimensionless for altitudes)."""

    point_idx: np.ndarray  # (Q,) int64
    point_k: np.ndarray  # (Q,)
    point_c: np.ndarray  # (Q,)
    pair_idx: np.ndarray  # (P, 2) int64
    pair_d: np.ndarray  # (P, 3) unit direction
    pair_k: np.ndarray  # (P,) stiffness along d
    pair_kx: np.ndarray  # (P,) stiffness across d
    pair_c: np.ndarray  # (P,) damping along d
    rank_idx: np.ndarray  # (R, 4) int64
    rank_g: np.ndarray  # (R, 12) gradient
    rank_k: np.ndarray  # (R,)
    rank_c: np.ndarray  # (R,)


def allocate(point_idx, pair_idx, rank_idx) -> Blocks:
    """Blocks for the given element indices (values uninitialised; forces fill them)."""
    q, p, r = len(point_idx), len(pair_idx), len(rank_idx)
    return Blocks(np.ascontiguousarray(point_idx, np.int64).reshape(q), np.zeros(q), np.zeros(q),
                  np.ascontiguousarray(pair_idx, np.int64).reshape(p, 2), np.zeros((p, 3)), np.zeros(p), np.zeros(p),
                  np.zeros(p), np.ascontiguousarray(rank_idx, np.int64).reshape(r, 4), np.zeros((r, 12)),
                  np.zeros(r), np.zeros(r))


def couplings(blocks: Blocks) -> np.ndarray:
    """Every particle pair an element couples, (k, 2) int64 (for the band ordering)."""
    rank = blocks.rank_idx
    parts = [blocks.pair_idx] + [rank[:, [a, b]] for a in range(4) for b in range(a)]
    return np.concatenate(parts).reshape(-1, 2) if parts else np.zeros((0, 2), np.int64)


# -- one element's product, shared by the serial and the chunk-parallel loops ---------------
@njit(inline="always")
def add_pair(out, i, j, t0, t1, t2):
    """out[i] += t and out[j] -= t: what a central pair adds (a spring's force, a pair
    block's product)."""
    out[i, 0] += t0
    out[i, 1] += t1
    out[i, 2] += t2
    out[j, 0] -= t0
    out[j, 1] -= t1
    out[j, 2] -= t2


@njit(inline="always")
def _point_one(b, hk, hd, p, out, e):
    i = b.point_idx[e]
    w = hk * b.point_k[e] + hd * b.point_c[e]
    out[i, 0] += w * p[i, 0]
    out[i, 1] += w * p[i, 1]
    out[i, 2] += w * p[i, 2]


@njit(inline="always")
def _pair_one(b, hk, hd, p, out, e):
    i, j = b.pair_idx[e, 0], b.pair_idx[e, 1]
    w0, w1, w2 = p[i, 0] - p[j, 0], p[i, 1] - p[j, 1], p[i, 2] - p[j, 2]
    e0, e1, e2 = b.pair_d[e, 0], b.pair_d[e, 1], b.pair_d[e, 2]
    a = e0 * w0 + e1 * w1 + e2 * w2
    alpha = hd * b.pair_c[e] + hk * b.pair_k[e]
    beta = hk * b.pair_kx[e]
    t0 = alpha * a * e0 + beta * (w0 - a * e0)
    t1 = alpha * a * e1 + beta * (w1 - a * e1)
    t2 = alpha * a * e2 + beta * (w2 - a * e2)
    add_pair(out, i, j, t0, t1, t2)


@njit(inline="always")
def _rank_one(b, hk, hd, p, out, e):
    g = b.rank_g
    gp = 0.0
    for q in range(4):
        i = b.rank_idx[e, q]
        gp += g[e, 3 * q] * p[i, 0] + g[e, 3 * q + 1] * p[i, 1] + g[e, 3 * q + 2] * p[i, 2]
    w = (hd * b.rank_c[e] + hk * b.rank_k[e]) * gp
    for q in range(4):
        i = b.rank_idx[e, q]
        out[i, 0] += w * g[e, 3 * q]
        out[i, 1] += w * g[e, 3 * q + 1]
        out[i, 2] += w * g[e, 3 * q + 2]


@njit(inline="always")
def _start(mass, with_mass, p, out, i):
    m = mass[i] if with_mass else 0.0
    out[i, 0] = m * p[i, 0]
    out[i, 1] = m * p[i, 1]
    out[i, 2] = m * p[i, 2]


@njit
def apply(b, mass, with_mass, hk, hd, p, out):
    """out = (with_mass M + hd C + hk K) p, element by element (serial)."""
    for i in range(p.shape[0]):
        _start(mass, with_mass, p, out, i)
    for e in range(b.point_idx.shape[0]):
        _point_one(b, hk, hd, p, out, e)
    for e in range(b.pair_idx.shape[0]):
        _pair_one(b, hk, hd, p, out, e)
    for e in range(b.rank_idx.shape[0]):
        _rank_one(b, hk, hd, p, out, e)


@pnjit
def apply_chunked(b, mass, with_mass, hk, hd, p, out, groups):
    """The same product, chunk by chunk in parallel. ``groups`` = (point order, ptr, pair
    order, ptr, rank order, ptr): the elements of each chunk of particles that no element
    crosses, in element order, so every row sums the same terms in the same order as
    ``apply``: bit-identical at any thread count."""
    pt_order, pt_ptr, pr_order, pr_ptr, rk_order, rk_ptr = groups
    for i in prange(p.shape[0]):
        _start(mass, with_mass, p, out, i)
    for c in prange(pr_ptr.shape[0] - 1):
        for e in range(pt_ptr[c], pt_ptr[c + 1]):
            _point_one(b, hk, hd, p, out, pt_order[e])
        for e in range(pr_ptr[c], pr_ptr[c + 1]):
            _pair_one(b, hk, hd, p, out, pr_order[e])
        for e in range(rk_ptr[c], rk_ptr[c + 1]):
            _rank_one(b, hk, hd, p, out, rk_order[e])


@njit
def diagonal(b, mass, hk, hd, diag):
    """diag (n, 3) = the diagonal of M + hd C + hk K (the Jacobi preconditioner)."""
    for i in range(diag.shape[0]):
        for c in range(3):
            diag[i, c] = mass[i]
    for e in range(b.point_idx.shape[0]):
        w = hk * b.point_k[e] + hd * b.point_c[e]
        for c in range(3):
            diag[b.point_idx[e], c] += w
    for e in range(b.pair_idx.shape[0]):
        alpha = hd * b.pair_c[e] + hk * b.pair_k[e]
        beta = hk * b.pair_kx[e]
        for c in range(3):
            d = b.pair_d[e, c]
            w = alpha * d * d + beta * (1.0 - d * d)
            diag[b.pair_idx[e, 0], c] += w
            diag[b.pair_idx[e, 1], c] += w
    for e in range(b.rank_idx.shape[0]):
        w = hd * b.rank_c[e] + hk * b.rank_k[e]
        for q in range(4):
            for c in range(3):
                diag[b.rank_idx[e, q], c] += w * b.rank_g[e, 3 * q + c] ** 2


def dense(b: Blocks, n: int, hk: float = 1.0, hd: float = 0.0) -> np.ndarray:
    """hd C + hk K as a dense (3n, 3n) matrix (tests and small problems)."""
    out = np.zeros((3 * n, 3 * n))
    eye = np.eye(3)
    for i, k, c in zip(b.point_idx, b.point_k, b.point_c):
        out[3 * i:3 * i + 3, 3 * i:3 * i + 3] += (hk * k + hd * c) * eye
    for (i, j), d, k, kx, c in zip(b.pair_idx, b.pair_d, b.pair_k, b.pair_kx, b.pair_c):
        dd = np.outer(d, d)
        blk = (hk * k + hd * c) * dd + hk * kx * (eye - dd)
        for a, bb, sign in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
            out[3 * a:3 * a + 3, 3 * bb:3 * bb + 3] += sign * blk
    for idx, g, k, c in zip(b.rank_idx, b.rank_g, b.rank_k, b.rank_c):
        rows = np.concatenate([np.arange(3 * i, 3 * i + 3) for i in idx])
        np.add.at(out, (rows[:, None], rows[None, :]), (hk * k + hd * c) * np.outer(g, g))
    return out
