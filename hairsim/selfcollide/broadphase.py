"""The self-collision filter's broad phase: which pairs of primitives can meet.

A spatial hash of the swept, thickness-inflated boxes, with cells as large as the largest
box; each overlapping pair is reported once (from the cell of its overlap's lowest
corner). The candidate pairs are kept as a Verlet list with a skin (the largest
thickness): rebuilt only when some particle's motion leaves its box grown by half the
skin. Every pair is still tested against its swept boxes (``boxes_meet``), so the result
does not depend on when the list was built.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .geometry import _row, point_triangle_distance, segment_distance


@njit(inline="always")
def _hash(ix, iy, iz, mask):
    return ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & mask


@njit
def _cells(lo, hi, inv):
    """Every cell of side 1 / inv that each box covers: rows (box, ix, iy, iz), (k, 4), in
    box order."""
    count = 0
    for j in range(lo.shape[0]):
        n_cells = 1
        for c in range(3):
            n_cells *= int(np.floor(hi[j, c] * inv)) - int(np.floor(lo[j, c] * inv)) + 1
        count += n_cells
    cells = np.empty((count, 4), np.int64)
    e = 0
    for j in range(lo.shape[0]):
        for ix in range(int(np.floor(lo[j, 0] * inv)), int(np.floor(hi[j, 0] * inv)) + 1):
            for iy in range(int(np.floor(lo[j, 1] * inv)), int(np.floor(hi[j, 1] * inv)) + 1):
                for iz in range(int(np.floor(lo[j, 2] * inv)), int(np.floor(hi[j, 2] * inv)) + 1):
                    cells[e, 0], cells[e, 1], cells[e, 2], cells[e, 3] = j, ix, iy, iz
                    e += 1
    return cells


@njit
def _largest_side(lo, hi, side):
    for i in range(lo.shape[0]):
        for c in range(3):
            side = max(side, hi[i, c] - lo[i, c])
    return side


@njit
def overlapping(lo_a, hi_a, lo_b, hi_b, same):
    """Pairs (i, j) of boxes a_i and b_j that overlap, each once, in order of i (a fixed
    order: impulses are applied in it); with ``same`` (a is b) only i < j."""
    na, nb = lo_a.shape[0], lo_b.shape[0]
    pairs = np.empty((max(16, 4 * (na + nb)), 2), np.int64)
    if na == 0 or nb == 0:
        return pairs[:0]
    cell = _largest_side(lo_b, hi_b, _largest_side(lo_a, hi_a, 0.0))
    if not cell > 0.0:
        cell = 1.0
    inv = 1.0 / cell
    # bucket the b boxes by cell (each covers at most 2 x 2 x 2 cells)
    cells_b = _cells(lo_b, hi_b, inv)
    size = 1
    while size < 2 * cells_b.shape[0]:
        size *= 2
    mask = size - 1
    start = np.zeros(size + 1, np.int64)
    for e in range(cells_b.shape[0]):
        start[_hash(cells_b[e, 1], cells_b[e, 2], cells_b[e, 3], mask) + 1] += 1
    for s in range(size):
        start[s + 1] += start[s]
    fill = start[:-1].copy()
    bucketed = np.empty(cells_b.shape[0], np.int64)
    for e in range(cells_b.shape[0]):
        s = _hash(cells_b[e, 1], cells_b[e, 2], cells_b[e, 3], mask)
        bucketed[fill[s]] = e
        fill[s] += 1
    cells_a = _cells(lo_a, hi_a, inv)
    count = 0
    for ea in range(cells_a.shape[0]):
        i, ix, iy, iz = cells_a[ea, 0], cells_a[ea, 1], cells_a[ea, 2], cells_a[ea, 3]
        s = _hash(ix, iy, iz, mask)
        for q in range(start[s], start[s + 1]):
            eb = bucketed[q]
            j = cells_b[eb, 0]
            if (same and j <= i) or cells_b[eb, 1] != ix or cells_b[eb, 2] != iy or cells_b[eb, 3] != iz:
                continue
            lo0, lo1, lo2 = max(lo_a[i, 0], lo_b[j, 0]), max(lo_a[i, 1], lo_b[j, 1]), max(lo_a[i, 2], lo_b[j, 2])
            if lo0 > min(hi_a[i, 0], hi_b[j, 0]) or lo1 > min(hi_a[i, 1], hi_b[j, 1]) or \
                    lo2 > min(hi_a[i, 2], hi_b[j, 2]):
                continue
            # report from the cell of the overlap's lowest corner only
            if int(np.floor(lo0 * inv)) != ix or int(np.floor(lo1 * inv)) != iy or int(np.floor(lo2 * inv)) != iz:
                continue
            if count == pairs.shape[0]:
                grown = np.empty((2 * count, 2), np.int64)
                grown[:count] = pairs
                pairs = grown
            pairs[count, 0], pairs[count, 1] = i, j
            count += 1
    return pairs[:count]


@njit(inline="always")
def _shares_pt(sc, k, j):
    p = sc.points[k]
    return p == sc.tris[j, 0] or p == sc.tris[j, 1] or p == sc.tris[j, 2]


@njit(inline="always")
def _shares_ee(sc, k, j):
    a0, a1, b0, b1 = sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]
    return a0 == b0 or a0 == b1 or a1 == b0 or a1 == b1


@njit(inline="always")
def _rest_close_pt(sc, k, j, thick):
    if sc.point_obj[k] != sc.tri_obj[j]:
        return False
    r = sc.tri_rest[j]
    return point_triangle_distance(_row(sc.point_rest, k), _row(r, 0), _row(r, 1), _row(r, 2)) < thick


@njit(inline="always")
def _rest_close_ee(sc, k, j, thick):
    if sc.edge_obj[k] != sc.edge_obj[j]:
        return False
    a, b = sc.edge_rest[k], sc.edge_rest[j]
    return segment_distance(_row(a, 0), _row(a, 1), _row(b, 0), _row(b, 1)) < thick


@njit
def _static_boxes(xlo, xhi, idx, half, pad):
    k, m = idx.shape[0], idx.shape[1]
    lo, hi = np.empty((k, 3)), np.empty((k, 3))
    for q in range(k):
        for c in range(3):
            a, b = np.inf, -np.inf
            for r in range(m):
                a, b = min(a, xlo[idx[q, r], c]), max(b, xhi[idx[q, r], c])
            margin = half[q] + pad + 1e-12 * (abs(a) + abs(b))
            lo[q, c], hi[q, c] = a - margin, b + margin
    return lo, hi


@njit
def _canonical(pairs):
    """Pairs sorted by (first, second): the order impulses are applied in, the same
    whenever the list was built."""
    if pairs.shape[0] < 2:
        return pairs.copy()
    key = pairs[:, 0] * (pairs[:, 1].max() + 1) + pairs[:, 1]
    return pairs[np.argsort(key, kind="mergesort")]


@njit
def skin(sc):
    """The Verlet list's skin [m]: the largest thickness."""
    s = 0.0
    for k in range(sc.point_half.shape[0]):
        s = max(s, 2.0 * sc.point_half[k])
    return s


@njit
def _can_collide(sc, raw, family):
    """The pairs of ``raw`` (point-triangle: family 0, edge-edge: 1) less mesh neighbours,
    in canonical order."""
    keep = np.zeros(raw.shape[0], np.bool_)
    for q in range(raw.shape[0]):
        k, j = raw[q, 0], raw[q, 1]
        if family == 0:
            keep[q] = not (_shares_pt(sc, k, j) or _rest_close_pt(sc, k, j, sc.point_half[k] + sc.tri_half[j]))
        else:
            keep[q] = not (_shares_ee(sc, k, j) or _rest_close_ee(sc, k, j, sc.edge_half[k] + sc.edge_half[j]))
    return _canonical(raw[keep])


@njit
def candidates(sc, xlo, xhi):
    """(point-triangle pairs, edge-edge pairs) whose swept boxes, inflated by their half
    thicknesses, can overlap while no particle leaves its box [xlo, xhi] (n, 3) grown by
    skin / 2; less mesh neighbours (sharing a particle, or closer than their thickness
    at rest within one object)."""
    npt, ntri, ned = sc.points.shape[0], sc.tris.shape[0], sc.edges.shape[0]
    pad = 0.5 * skin(sc)
    pt = np.zeros((0, 2), np.int64)
    if ntri > 0:
        lo_p, hi_p = _static_boxes(xlo, xhi, sc.points.reshape(npt, 1), sc.point_half, pad)
        lo_t, hi_t = _static_boxes(xlo, xhi, sc.tris, sc.tri_half, pad)
        pt = _can_collide(sc, overlapping(lo_p, hi_p, lo_t, hi_t, False), 0)
    ee = np.zeros((0, 2), np.int64)
    if ned > 1:
        lo_e, hi_e = _static_boxes(xlo, xhi, sc.edges, sc.edge_half, pad)
        ee = _can_collide(sc, overlapping(lo_e, hi_e, lo_e, hi_e, True), 1)
    return pt, ee


@njit
def _within(sc, xlo, xhi, x0, u, h):
    """Whether every particle's motion over the substep stays inside its box grown by
    skin / 2 (the candidate lists built for the boxes still hold)."""
    if xlo.shape[0] != x0.shape[0]:
        return False
    half = 0.5 * skin(sc)
    for k in range(sc.points.shape[0]):
        i = sc.points[k]
        for c in range(3):
            a, b = x0[i, c], x0[i, c] + h * u[i, c]
            if min(a, b) < xlo[i, c] - half or max(a, b) > xhi[i, c] + half:
                return False
    return True


@njit
def _motion_boxes(sc, x0, u, h):
    n = x0.shape[0]
    xlo, xhi = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(sc.points.shape[0]):
        i = sc.points[k]
        for c in range(3):
            a, b = x0[i, c], x0[i, c] + h * u[i, c]
            xlo[i, c], xhi[i, c] = min(a, b), max(a, b)
    return xlo, xhi


@njit(inline="always")
def _boxes_meet(x0, u, h, ids, m, half_a, half_b):
    """Whether the swept boxes of particles ids[:m] (grown by half_a) and ids[m:] (grown by
    half_b) overlap: the test that decides which pairs act, whatever the list holds."""
    for c in range(3):
        alo, ahi, blo, bhi = np.inf, -np.inf, np.inf, -np.inf
        for q in range(4):
            i = ids[q]
            p, e = x0[i, c], x0[i, c] + h * u[i, c]
            if q < m:
                alo, ahi = min(alo, p, e), max(ahi, p, e)
            else:
                blo, bhi = min(blo, p, e), max(bhi, p, e)
        if alo - half_a > bhi + half_b or blo - half_b > ahi + half_a:
            return False
    return True


@njit
def _valid(sc, lists, x0, u, h):
    """The candidate lists, rebuilt if some particle's motion left them."""
    if _within(sc, lists[2], lists[3], x0, u, h):
        return lists
    xlo, xhi = _motion_boxes(sc, x0, u, h)
    pt, ee = candidates(sc, xlo, xhi)
    return pt, ee, xlo, xhi


@njit
def no_lists():
    """Empty candidate lists (built at the first substep that needs them)."""
    return np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64), np.zeros((0, 3)), np.zeros((0, 3))
