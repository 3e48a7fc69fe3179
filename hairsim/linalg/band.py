"""A block-banded Cholesky preconditioner for the implicit solvers' CG, assembled from the
element blocks of ``linalg.blocks`` (it never sees a force).

Particles are renumbered by reverse Cuthill-McKee (breadth-first from a peripheral
particle of each connected piece), so that the particles a spring or altitude term couples
sit close in the new order. A hair strand with its virtual particles is then a narrow band
(a few particles wide), and the band holds every one of its couplings: the factorisation
is the exact inverse and CG converges in one or two iterations, where Jacobi needs
hundreds on a stiff strand (the condition number grows like (h^2 k / m) n^2).

Elements that do not fit in the band (cloth, volumes, wide attachments) keep only their
diagonal 3 x 3 blocks. Each element's contribution is positive semi-definite and so is its
block diagonal, so the banded matrix stays symmetric positive definite and the factorisation
cannot break down in exact arithmetic (a non-positive pivot from rounding falls back to
Jacobi for that solve). Rows of nailed and scripted particles are identity, as the
constraint filter makes them.

Cost per solve: about 15 B^2 flops per particle to factor (B the band width in particles)
and 36 B per particle per CG iteration to apply.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, pnjit, prange

MAX_BAND = 8  # particles; wider couplings are left to the block diagonal, unless
DIRECT_BUDGET = 2e7  # n B^2 up to this: the whole band is kept and factored exactly (a 64 x 64
# cloth, B = 66, is 1.8e7: about 0.3 s per factor on this machine's one core; Jacobi needs
# thousands of iterations on the same Newton systems at h = 1/60 and does not converge)
CHUNKS = 64  # independent row ranges factored and solved in parallel (fixed: results do not
# depend on the thread count)


@njit
def _rcm(n, ptr, nbr):
    """Reverse Cuthill-McKee order (new -> old) of the graph given as CSR (ptr, nbr)."""
    degree = ptr[1:] - ptr[:-1]
    seen = np.zeros(n, np.bool_)
    order = np.empty(n, np.int64)
    by_degree = np.argsort(degree, kind="mergesort")
    head = 0
    for start in by_degree:
        if seen[start]:
            continue
        # a pseudo-peripheral start: the last particle reached from `start`, twice
        for _ in range(2):
            seen_tmp = np.zeros(n, np.bool_)
            queue = [start]
            seen_tmp[start] = True
            q = 0
            while q < len(queue):
                a = queue[q]
                q += 1
                for e in range(ptr[a], ptr[a + 1]):
                    b = nbr[e]
                    if not seen_tmp[b]:
                        seen_tmp[b] = True
                        queue.append(b)
            start = queue[-1]
        tail = head
        order[tail] = start
        seen[start] = True
        tail += 1
        while head < tail:
            a = order[head]
            head += 1
            lo = tail
            for e in range(ptr[a], ptr[a + 1]):
                b = nbr[e]
                if not seen[b]:
                    seen[b] = True
                    order[tail] = b
                    tail += 1
            # neighbours by increasing degree (insertion sort: they are few)
            for u in range(lo + 1, tail):
                w = order[u]
                v = u - 1
                while v >= lo and degree[order[v]] > degree[w]:
                    order[v + 1] = order[v]
                    v -= 1
                order[v + 1] = w
    return order[::-1].copy()


def band_ordering(n: int, pairs: np.ndarray):
    """(perm new->old, iperm old->new, band width B, complete, chunks) for couplings
    ``pairs``; B is the span of the couplings if it is at most MAX_BAND or n B^2 is within
    DIRECT_BUDGET, else MAX_BAND; ``complete`` when the band holds every coupling (the
    factor is exact); ``chunks`` (k+1,) row boundaries, in the new order, that no coupling crosses
    (whole connected pieces, e.g. strands), about n / CHUNKS rows each."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    both = np.concatenate([pairs, pairs[:, ::-1]])
    key = np.unique(both[:, 0] * n + both[:, 1]) if len(both) else np.zeros(0, np.int64)
    src, dst = key // n, key % n
    ptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=ptr[1:])
    perm = _rcm(n, ptr, dst.astype(np.int64)) if n else np.zeros(0, np.int64)
    iperm = np.empty(n, np.int64)
    iperm[perm] = np.arange(n)
    span = int(np.abs(iperm[pairs[:, 0]] - iperm[pairs[:, 1]]).max()) if len(pairs) else 0
    complete = span <= MAX_BAND or n * span * span <= DIRECT_BUDGET
    return perm, iperm, span if complete else MAX_BAND, complete, _chunks(n, iperm[pairs])


def _chunks(n: int, new_pairs: np.ndarray) -> np.ndarray:
    """Row boundaries no coupling crosses, grouped into about CHUNKS ranges."""
    tied = np.zeros(n + 1, np.int64)  # tied[p] > 0: row p is coupled to a row before it
    if len(new_pairs):
        lo, hi = new_pairs.min(axis=1), new_pairs.max(axis=1)
        np.add.at(tied, lo + 1, 1)
        np.add.at(tied, hi + 1, -1)
    free_cut = np.flatnonzero(np.cumsum(tied)[:n] == 0)  # rows that start a piece
    cuts = [0]
    step = max(1, n // CHUNKS)
    for p in free_cut:
        if p - cuts[-1] >= step:
            cuts.append(int(p))
    return np.array(cuts + [n], dtype=np.int64)


@njit(inline="always")
def _add_block(lb, iperm, band, i, j, sign, m00, m01, m02, m11, m12, m22):
    """lb[(i, j)] += sign * sym3(m) in the new order, if (i, j) lies in the band."""
    a, b = iperm[i], iperm[j]
    if a < b:
        a, b = b, a
    k = a - b
    if k > band:
        return False
    lb[a, k, 0, 0] += sign * m00
    lb[a, k, 0, 1] += sign * m01
    lb[a, k, 0, 2] += sign * m02
    lb[a, k, 1, 0] += sign * m01
    lb[a, k, 1, 1] += sign * m11
    lb[a, k, 1, 2] += sign * m12
    lb[a, k, 2, 0] += sign * m02
    lb[a, k, 2, 1] += sign * m12
    lb[a, k, 2, 2] += sign * m22
    return True


def element_chunks(chunks: np.ndarray, iperm: np.ndarray, first: np.ndarray):
    """(order, ptr): elements grouped by the chunk of their first particle, in their own
    order within a chunk, so each chunk assembles its rows alone and always in the same
    order (no coupling crosses a chunk, so an element's rows are all in its chunk)."""
    n = iperm.shape[0]
    row_chunk = np.searchsorted(chunks, np.arange(n), side="right") - 1
    which = row_chunk[iperm[first]] if len(first) else np.zeros(0, np.int64)
    order = np.argsort(which, kind="stable").astype(np.int64)
    ptr = np.zeros(len(chunks), np.int64)
    np.cumsum(np.bincount(which, minlength=len(chunks) - 1), out=ptr[1:])
    return order, ptr


@pnjit
def start(lb, iperm, free, diag):
    """Clear lb; diagonal blocks diag[i] I for free particles, identity for constrained."""
    for i in prange(free.shape[0]):
        a = iperm[i]
        lb[a] = 0.0
        for c in range(3):
            lb[a, 0, c, c] = diag[i] if free[i] else 1.0


@pnjit
def add_blocks(lb, iperm, band, free, b, hk, hd, groups):
    """Every element's 3 x 3 blocks, chunk by chunk in parallel (see element_chunks)."""
    pt_order, pt_ptr, pr_order, pr_ptr, rk_order, rk_ptr = groups
    for c in prange(pr_ptr.shape[0] - 1):
        for e in range(pt_ptr[c], pt_ptr[c + 1]):
            _add_point(lb, iperm, free, b, hk, hd, pt_order[e])
        for e in range(pr_ptr[c], pr_ptr[c + 1]):
            _add_pair(lb, iperm, band, free, b, hk, hd, pr_order[e])
        for e in range(rk_ptr[c], rk_ptr[c + 1]):
            _add_rank(lb, iperm, band, free, b, hk, hd, rk_order[e])


@njit(inline="always")
def _add_point(lb, iperm, free, b, hk, hd, e):
    i = b.point_idx[e]
    if free[i]:
        w = hk * b.point_k[e] + hd * b.point_c[e]
        a = iperm[i]
        for c in range(3):
            lb[a, 0, c, c] += w


@njit(inline="always")
def _add_pair(lb, iperm, band, free, b, hk, hd, s):
    i, j = b.pair_idx[s, 0], b.pair_idx[s, 1]
    e0, e1, e2 = b.pair_d[s, 0], b.pair_d[s, 1], b.pair_d[s, 2]
    alpha = hd * b.pair_c[s] + hk * b.pair_k[s]
    beta = hk * b.pair_kx[s]
    ab = alpha - beta
    m00, m01, m02 = ab * e0 * e0 + beta, ab * e0 * e1, ab * e0 * e2
    m11, m12, m22 = ab * e1 * e1 + beta, ab * e1 * e2, ab * e2 * e2 + beta
    if free[i]:
        _add_block(lb, iperm, band, i, i, 1.0, m00, m01, m02, m11, m12, m22)
    if free[j]:
        _add_block(lb, iperm, band, j, j, 1.0, m00, m01, m02, m11, m12, m22)
    if free[i] and free[j]:
        _add_block(lb, iperm, band, i, j, -1.0, m00, m01, m02, m11, m12, m22)


@njit
def _add_rank(lb, iperm, band, free, b, hk, hd, s):
    idx, grad = b.rank_idx, b.rank_g
    w = hd * b.rank_c[s] + hk * b.rank_k[s]
    inside = True
    for q in range(4):
        for r in range(q):
            if abs(iperm[idx[s, q]] - iperm[idx[s, r]]) > band:
                inside = False
    for q in range(4):
        i = idx[s, q]
        if not free[i]:
            continue
        for r in range(q + 1):
            j = idx[s, r]
            if (r != q and not inside) or not free[j]:
                continue
            gq0, gq1, gq2 = grad[s, 3 * q], grad[s, 3 * q + 1], grad[s, 3 * q + 2]
            gr0, gr1, gr2 = grad[s, 3 * r], grad[s, 3 * r + 1], grad[s, 3 * r + 2]
            a, bb = iperm[i], iperm[j]
            if a < bb:  # store the lower block (a > bb): swap the outer product's roles
                a, bb = bb, a
                gq0, gq1, gq2, gr0, gr1, gr2 = gr0, gr1, gr2, gq0, gq1, gq2
            k = a - bb
            lb[a, k, 0, 0] += w * gq0 * gr0
            lb[a, k, 0, 1] += w * gq0 * gr1
            lb[a, k, 0, 2] += w * gq0 * gr2
            lb[a, k, 1, 0] += w * gq1 * gr0
            lb[a, k, 1, 1] += w * gq1 * gr1
            lb[a, k, 1, 2] += w * gq1 * gr2
            lb[a, k, 2, 0] += w * gq2 * gr0
            lb[a, k, 2, 1] += w * gq2 * gr1
            lb[a, k, 2, 2] += w * gq2 * gr2


@pnjit
def constrain(lb, perm, band, count, normal):
    """In place, before ``factor``: the assembled band B -> S B S + (I - S), S the contact
    filter (``count``, ``normal``: S_i = I - sum_q n_q n_q^T, 0 for three directions), so
    that the factor inverts the filtered system CG solves and stays exact with contacts."""
    for a in prange(lb.shape[0]):
        i = perm[a]
        for k in range(min(band, a) + 1):
            j = perm[a - k]
            if count[i] == 0 and count[j] == 0:
                continue
            blk = lb[a, k]
            _project_rows(blk, count[i], normal[i])
            _project_rows(blk.T, count[j], normal[j])  # blk S = (S blk^T)^T, S symmetric
            if k == 0 and count[i] >= 3:
                for r in range(3):
                    blk[r, r] = 1.0
            elif k == 0:  # + (I - S_i) = sum_q n_q n_q^T
                for q in range(count[i]):
                    for r in range(3):
                        for c in range(3):
                            blk[r, c] += normal[i, q, r] * normal[i, q, c]


@njit(inline="always")
def _project_rows(blk, cnt, nrm):
    """blk <- S blk (and, given blk.T, blk <- blk S)."""
    if cnt >= 3:
        blk[:] = 0.0
        return
    for q in range(cnt):
        for c in range(3):
            a = nrm[q, 0] * blk[0, c] + nrm[q, 1] * blk[1, c] + nrm[q, 2] * blk[2, c]
            for r in range(3):
                blk[r, c] -= a * nrm[q, r]


@njit
def _chol3(s, out, inv):
    """Lower Cholesky factor of the 3 x 3 SPD block s and its inverse; False on a bad pivot."""
    a = s[0, 0]
    if not a > 0.0:
        return False
    l00 = np.sqrt(a)
    l10 = s[1, 0] / l00
    l20 = s[2, 0] / l00
    a = s[1, 1] - l10 * l10
    if not a > 0.0:
        return False
    l11 = np.sqrt(a)
    l21 = (s[2, 1] - l20 * l10) / l11
    a = s[2, 2] - l20 * l20 - l21 * l21
    if not a > 0.0:
        return False
    l22 = np.sqrt(a)
    out[0, 0], out[0, 1], out[0, 2] = l00, 0.0, 0.0
    out[1, 0], out[1, 1], out[1, 2] = l10, l11, 0.0
    out[2, 0], out[2, 1], out[2, 2] = l20, l21, l22
    i00, i11, i22 = 1.0 / l00, 1.0 / l11, 1.0 / l22
    i10 = -l10 * i00 * i11
    i21 = -l21 * i11 * i22
    i20 = -(l20 * i00 + l21 * i10) * i22
    inv[0, 0], inv[0, 1], inv[0, 2] = i00, 0.0, 0.0
    inv[1, 0], inv[1, 1], inv[1, 2] = i10, i11, 0.0
    inv[2, 0], inv[2, 1], inv[2, 2] = i20, i21, i22
    return True


@njit
def _factor_rows(lb, band, linv, lo, hi):
    s = np.empty((3, 3))
    for i in range(lo, hi):
        for k in range(min(band, i - lo), -1, -1):
            j = i - k
            for a in range(3):
                for b in range(3):
                    s[a, b] = lb[i, k, a, b]
            # s -= sum_m L(i, m) L(j, m)^T over m < j within both bands (and this chunk)
            for m in range(max(i - band, lo), j):
                ki, kj = i - m, j - m
                for a in range(3):
                    for b in range(3):
                        s[a, b] -= (lb[i, ki, a, 0] * lb[j, kj, b, 0] + lb[i, ki, a, 1] * lb[j, kj, b, 1]
                                    + lb[i, ki, a, 2] * lb[j, kj, b, 2])
            if k == 0:
                if not _chol3(s, lb[i, 0], linv[i]):
                    return False
            else:  # L(i, j) = s L(j, j)^-T
                for a in range(3):
                    for b in range(3):
                        lb[i, k, a, b] = (s[a, 0] * linv[j, b, 0] + s[a, 1] * linv[j, b, 1]
                                          + s[a, 2] * linv[j, b, 2])
    return True


@pnjit
def factor(lb, band, linv, chunks):
    """In place: lb (n, band+1, 3, 3), lower blocks (i, i-k) of A -> of its Cholesky factor,
    each chunk of rows on its own (no coupling crosses a chunk boundary). ``linv`` gets
    the inverse of each diagonal factor. False if a pivot is not positive."""
    nc = chunks.shape[0] - 1
    ok = np.ones(nc, np.bool_)
    for c in prange(nc):
        ok[c] = _factor_rows(lb, band, linv, chunks[c], chunks[c + 1])
    return ok.all()


@pnjit
def apply(lb, band, linv, perm, r, z, y, chunks):
    """z = (L L^T)^-1 r in the original order; y is (n, 3) scratch. Chunks in parallel."""
    for c in prange(chunks.shape[0] - 1):
        _apply_rows(lb, band, linv, perm, r, z, y, chunks[c], chunks[c + 1])


@njit
def _apply_rows(lb, band, linv, perm, r, z, y, lo, hi):
    for i in range(lo, hi):  # forward: L y = P r
        o = perm[i]
        t0, t1, t2 = r[o, 0], r[o, 1], r[o, 2]
        for k in range(1, min(band, i - lo) + 1):
            j = i - k
            t0 -= lb[i, k, 0, 0] * y[j, 0] + lb[i, k, 0, 1] * y[j, 1] + lb[i, k, 0, 2] * y[j, 2]
            t1 -= lb[i, k, 1, 0] * y[j, 0] + lb[i, k, 1, 1] * y[j, 1] + lb[i, k, 1, 2] * y[j, 2]
            t2 -= lb[i, k, 2, 0] * y[j, 0] + lb[i, k, 2, 1] * y[j, 1] + lb[i, k, 2, 2] * y[j, 2]
        y[i, 0] = linv[i, 0, 0] * t0
        y[i, 1] = linv[i, 1, 0] * t0 + linv[i, 1, 1] * t1
        y[i, 2] = linv[i, 2, 0] * t0 + linv[i, 2, 1] * t1 + linv[i, 2, 2] * t2
    for i in range(hi - 1, lo - 1, -1):  # backward: L^T w = y, in y
        t0, t1, t2 = y[i, 0], y[i, 1], y[i, 2]
        for k in range(1, min(band, hi - 1 - i) + 1):
            j = i + k  # block (j, i) = lb[j, k]; its transpose times w_j
            t0 -= lb[j, k, 0, 0] * y[j, 0] + lb[j, k, 1, 0] * y[j, 1] + lb[j, k, 2, 0] * y[j, 2]
            t1 -= lb[j, k, 0, 1] * y[j, 0] + lb[j, k, 1, 1] * y[j, 1] + lb[j, k, 2, 1] * y[j, 2]
            t2 -= lb[j, k, 0, 2] * y[j, 0] + lb[j, k, 1, 2] * y[j, 1] + lb[j, k, 2, 2] * y[j, 2]
        w2 = linv[i, 2, 2] * t2
        w1 = linv[i, 1, 1] * t1 + linv[i, 2, 1] * t2
        w0 = linv[i, 0, 0] * t0 + linv[i, 1, 0] * t1 + linv[i, 2, 0] * t2
        y[i, 0], y[i, 1], y[i, 2] = w0, w1, w2
    for i in range(lo, hi):
        o = perm[i]
        z[o, 0], z[o, 1], z[o, 2] = y[i, 0], y[i, 1], y[i, 2]
