"""Preconditioned conjugate gradients on A = M + hd C + hk K, matrix-free over the element
blocks, with the constraint filter of Baraff & Witkin 1998 (section 5.3): rows of nailed
and scripted particles (inverse mass 0) are projected out of every residual and search
direction, so the solution is 0 there; a particle in contact has up to three orthonormal
constrained directions (``count``, ``normal``: a collider's normal, two of them, or all
three for a sticking particle), S_i = I - sum_k n_k n_k^T, and the solution has no
component along them.

The preconditioner is the block-banded Cholesky factor of ``linalg.band`` (exact for hair
strands: one iteration) or Jacobi (A's diagonal).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import PARALLEL_MIN_ITEMS, njit
from . import band as _band
from .blocks import apply, apply_chunked, couplings, diagonal

PRECONDITIONERS = ("auto", "band", "jacobi")
BAND_MEMORY_LIMIT = 512 * 2**20  # bytes for the band factor; above it the band is the block diagonal


class Plan(NamedTuple):
    """The preconditioner's ordering and buffers (rebuilt only when the couplings change)."""

    use_band: bool
    perm: np.ndarray  # (n,) new -> old
    iperm: np.ndarray  # (n,) old -> new
    band: int  # band width in particles
    lb: np.ndarray  # (n, band+1, 3, 3) lower blocks
    linv: np.ndarray  # (n, 3, 3) inverses of the diagonal factors
    scratch: np.ndarray  # (n, 3)
    chunks: np.ndarray  # (k+1,) row ranges no element crosses
    groups: tuple  # (point order, ptr, pair order, ptr, rank order, ptr) per chunk
    exact: bool  # the band holds every coupling: the factor is A's exact inverse


class Work(NamedTuple):
    r: np.ndarray
    z: np.ndarray
    p: np.ndarray
    ap: np.ndarray
    diag: np.ndarray


def workspace(n: int) -> Work:
    return Work(*(np.empty((n, 3)) for _ in range(5)))


def plan(blocks, n: int, preconditioner: str) -> Plan:
    """The band ordering of the blocks' couplings, or a Jacobi plan."""
    e = np.zeros(0, np.int64)
    one = np.zeros(1, np.int64)
    if preconditioner != "jacobi":
        perm, iperm, band, complete, chunks = _band.band_ordering(n, couplings(blocks))
        if n * (band + 1) * 72 > BAND_MEMORY_LIMIT:
            band = 0  # block Jacobi
        if preconditioner == "band" or complete:
            groups = sum((_band.element_chunks(chunks, iperm, first) for first in
                          (blocks.point_idx, blocks.pair_idx[:, 0], blocks.rank_idx[:, 0])), ())
            return Plan(True, perm, iperm, band, np.zeros((n, band + 1, 3, 3)), np.zeros((n, 3, 3)),
                        np.zeros((n, 3)), chunks, groups, bool(complete and band > 0))
    return Plan(False, e, e, 0, np.zeros((0, 1, 3, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), one,
                (e, one, e, one, e, one), False)


@njit
def product(blocks, mass, with_mass, hk, hd, p, out, pl):
    """out = (with_mass M + hd C + hk K) p; chunk-parallel when the plan has the chunks."""
    if pl.use_band and pl.chunks.shape[0] > 2 and p.shape[0] >= PARALLEL_MIN_ITEMS:
        apply_chunked(blocks, mass, with_mass, hk, hd, p, out, pl.groups)
    else:
        apply(blocks, mass, with_mass, hk, hd, p, out)


def no_filter(n: int):
    """(count, normal) of a filter that constrains nothing."""
    return np.zeros(n, np.int64), np.zeros((n, 3, 3))


@njit
def apply_filter(count, normal, z):
    """z <- S z: remove the components along each particle's constrained directions."""
    for i in range(z.shape[0]):
        c = count[i]
        if c == 0:
            continue
        if c >= 3:
            z[i, 0] = z[i, 1] = z[i, 2] = 0.0
            continue
        for k in range(c):
            a = z[i, 0] * normal[i, k, 0] + z[i, 1] * normal[i, k, 1] + z[i, 2] * normal[i, k, 2]
            z[i, 0] -= a * normal[i, k, 0]
            z[i, 1] -= a * normal[i, k, 1]
            z[i, 2] -= a * normal[i, k, 2]


@njit
def dot(a, b, free):
    """sum over the free rows of a . b (n, 3)."""
    s = 0.0
    for i in range(a.shape[0]):
        if free[i]:
            s += a[i, 0] * b[i, 0] + a[i, 1] * b[i, 1] + a[i, 2] * b[i, 2]
    return s


@njit
def _precondition(banded, pl, diag, free, r, z):
    if banded:
        _band.apply(pl.lb, pl.band, pl.linv, pl.perm, r, z, pl.scratch, pl.chunks)
        for i in range(r.shape[0]):
            if not free[i]:
                z[i, 0] = z[i, 1] = z[i, 2] = 0.0
    else:
        for i in range(r.shape[0]):
            for c in range(3):
                z[i, c] = r[i, c] / diag[i, c]


@njit
def _factor(blocks, mass, hk, hd, free, pl, diag, filtered, count, normal):
    """Factor the band (True), or fill the Jacobi diagonal (False); ``filtered``: the band
    of the filtered system S A S + (I - S)."""
    if pl.use_band:
        _band.start(pl.lb, pl.iperm, free, mass)
        _band.add_blocks(pl.lb, pl.iperm, pl.band, free, blocks, hk, hd, pl.groups)
        if filtered:
            _band.constrain(pl.lb, pl.perm, pl.band, count, normal)
        if _band.factor(pl.lb, pl.band, pl.linv, pl.chunks):
            return True
    diagonal(blocks, mass, hk, hd, diag)
    return False


@njit
def solve(blocks, mass, hk, hd, free, rhs, x, tol, max_iterations, pl, work, count, normal):
    """Solve S A S x = S rhs to |r| <= tol |S rhs| (at most ``max_iterations``), warm-started
    from x unless the factor is exact; S is the filter (nailed rows and the constrained
    directions ``count``, ``normal``; rhs is filtered in place). Returns (iterations, final
    relative residual)."""
    r, z, p, ap, diag = work
    n = x.shape[0]
    filtered = False
    for i in range(n):
        if count[i] > 0:
            filtered = True
            break
    if filtered:
        apply_filter(count, normal, rhs)
    banded = _factor(blocks, mass, hk, hd, free, pl, diag, filtered, count, normal)
    if banded and pl.exact and not filtered:  # one iteration solves it from zero, and the first product is saved
        x[:] = 0.0
        for i in range(n):
            for c in range(3):
                r[i, c] = rhs[i, c]
    else:
        for i in range(n):
            if not free[i]:
                x[i, 0] = x[i, 1] = x[i, 2] = 0.0
        if filtered:
            apply_filter(count, normal, x)
        product(blocks, mass, True, hk, hd, x, ap, pl)
        for i in range(n):
            for c in range(3):
                r[i, c] = (rhs[i, c] - ap[i, c]) if free[i] else 0.0
        if filtered:
            apply_filter(count, normal, r)
    _precondition(banded, pl, diag, free, r, z)
    if filtered:
        apply_filter(count, normal, z)
    for i in range(n):
        for c in range(3):
            p[i, c] = z[i, c]
    bnorm2 = dot(rhs, rhs, free)
    rz = dot(r, z, free)
    rr = dot(r, r, free)
    it = 0
    while it < max_iterations and rr > tol * tol * bnorm2:
        product(blocks, mass, True, hk, hd, p, ap, pl)
        pap = dot(p, ap, free)
        if pap <= 0.0:
            break
        alpha = rz / pap
        for i in range(n):
            if free[i]:
                for c in range(3):
                    x[i, c] += alpha * p[i, c]
                    r[i, c] -= alpha * ap[i, c]
        if filtered:
            apply_filter(count, normal, r)
        _precondition(banded, pl, diag, free, r, z)
        if filtered:
            apply_filter(count, normal, z)
        rz_new = dot(r, z, free)
        beta = rz_new / rz
        rz = rz_new
        for i in range(n):
            for c in range(3):
                p[i, c] = (z[i, c] + beta * p[i, c]) if free[i] else 0.0
        rr = dot(r, r, free)
        it += 1
    return it, np.sqrt(rr / bnorm2) if bnorm2 > 0.0 else 0.0
