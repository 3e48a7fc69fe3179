"""Independent checks of self-contact, in NumPy (no hairsim code): counts of edge-triangle
intersections (Moller & Trumbore 1997) and segment-segment distances and crossings."""

from __future__ import annotations

import numpy as np


def unique_edges(tris: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0)


def _box_pairs(lo_a, hi_a, lo_b, hi_b, chunk=512):
    """(i, j) with overlapping boxes, brute force in chunks."""
    out = []
    for s in range(0, len(lo_a), chunk):
        la, ha = lo_a[s:s + chunk, None, :], hi_a[s:s + chunk, None, :]
        ok = np.all((la <= hi_b[None]) & (lo_b[None] <= ha), axis=2)
        i, j = np.nonzero(ok)
        out.append(np.stack([i + s, j], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), np.int64)


def edge_triangle_intersections(x: np.ndarray, tris: np.ndarray) -> int:
    """How many (edge, triangle) pairs that share no vertex intersect: the edge segment
    crosses the triangle's interior or boundary."""
    edges = unique_edges(tris)
    ea, eb = x[edges[:, 0]], x[edges[:, 1]]
    ta, tb, tc = x[tris[:, 0]], x[tris[:, 1]], x[tris[:, 2]]
    pairs = _box_pairs(np.minimum(ea, eb), np.maximum(ea, eb), np.minimum(np.minimum(ta, tb), tc),
                       np.maximum(np.maximum(ta, tb), tc))
    if not len(pairs):
        return 0
    e, t = edges[pairs[:, 0]], tris[pairs[:, 1]]
    share = (e[:, :, None] == t[:, None, :]).any(axis=(1, 2))
    pairs, e, t = pairs[~share], e[~share], t[~share]
    p, q = x[e[:, 0]], x[e[:, 1]]
    a, b, c = x[t[:, 0]], x[t[:, 1]], x[t[:, 2]]
    d = q - p
    e1, e2 = b - a, c - a
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    # an edge in the triangle's plane (within rounding) does not cross it
    ok = np.abs(det) > 1e-9 * np.linalg.norm(d, axis=1) * np.linalg.norm(np.cross(e1, e2), axis=1)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = p - a
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    v = np.einsum("ij,ij->i", d, qv) * inv
    s = np.einsum("ij,ij->i", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s >= 0) & (s <= 1)
    return int(hit.sum())


def segment_pairs_distance(x: np.ndarray, segs: np.ndarray, group: np.ndarray, reach: float):
    """(pairs (k, 2), distances (k,), parameters s, t) of segments of different groups
    whose boxes come within ``reach``."""
    a, b = x[segs[:, 0]], x[segs[:, 1]]
    lo, hi = np.minimum(a, b) - reach, np.maximum(a, b) + reach
    pairs = _box_pairs(lo, hi, lo, hi)
    pairs = pairs[(pairs[:, 0] < pairs[:, 1]) & (group[pairs[:, 0]] != group[pairs[:, 1]])]
    distance, s, t = _closest_segments(a[pairs[:, 0]], b[pairs[:, 0]], a[pairs[:, 1]], b[pairs[:, 1]])
    return pairs, distance, s, t


def _closest_segments(p1, q1, p2, q2):
    """(distances, s, t) between segments p1 q1 and p2 q2, row by row (Ericson 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    aa, ee = np.einsum("ij,ij->i", d1, d1), np.einsum("ij,ij->i", d2, d2)
    bb, cc, ff = np.einsum("ij,ij->i", d1, d2), np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    den = aa * ee - bb * bb
    s = np.clip(np.where(den > 1e-14 * aa * ee, (bb * ff - cc * ee) / np.where(den > 0, den, 1), 0.0), 0, 1)
    t = (bb * s + ff) / ee
    s = np.where(t < 0, np.clip(-cc / aa, 0, 1), np.where(t > 1, np.clip((bb - cc) / aa, 0, 1), s))
    t = np.clip(t, 0, 1)
    return np.linalg.norm((p1 + s[:, None] * d1) - (p2 + t[:, None] * d2), axis=1), s, t


def crossings(x0: np.ndarray, x1: np.ndarray, segs: np.ndarray, group: np.ndarray, touch: float,
              samples: int = 64) -> int:
    """Pairs of segments of different groups that pass through each other when every
    particle moves on the straight line from x0 to x1: at a time the four ends are coplanar
    (a root of det(a1 - a0, b1 - b0, b0 - a0)(t), bracketed on ``samples`` intervals and
    bisected) the segments are closer than ``touch``. Only pairs whose swept boxes meet
    are tested."""
    a0, a1, b0, b1 = x0[segs[:, 0]], x0[segs[:, 1]], x1[segs[:, 0]], x1[segs[:, 1]]
    lo = np.minimum(np.minimum(a0, a1), np.minimum(b0, b1)) - touch
    hi = np.maximum(np.maximum(a0, a1), np.maximum(b0, b1)) + touch
    pairs = _box_pairs(lo, hi, lo, hi)
    pairs = pairs[(pairs[:, 0] < pairs[:, 1]) & (group[pairs[:, 0]] != group[pairs[:, 1]])]
    if not len(pairs):
        return 0
    ends = [segs[pairs[:, 0], 0], segs[pairs[:, 0], 1], segs[pairs[:, 1], 0], segs[pairs[:, 1], 1]]
    p0 = [x0[e][:, None, :] for e in ends]
    dp = [(x1[e] - x0[e])[:, None, :] for e in ends]

    def cubic(t):
        q = [p + t[..., None] * d for p, d in zip(p0, dp)]
        return np.einsum("kmi,kmi->km", np.cross(q[1] - q[0], q[3] - q[2]), q[2] - q[0])

    def rows_cubic(rows, t):
        q = [p[rows, 0] + t[:, None] * d[rows, 0] for p, d in zip(p0, dp)]
        return np.einsum("ki,ki->k", np.cross(q[1] - q[0], q[3] - q[2]), q[2] - q[0])

    t = np.broadcast_to(np.linspace(0.0, 1.0, samples + 1), (len(pairs), samples + 1))
    f = cubic(t)
    hit = np.zeros(len(pairs), bool)
    for j in range(samples):
        flo = f[:, j]
        bracket = (np.sign(flo) != np.sign(f[:, j + 1])) | (flo == 0.0)
        rows = np.flatnonzero(bracket & ~hit)
        if not len(rows):
            continue
        lo_t, hi_t, fl = t[rows, j].copy(), t[rows, j + 1].copy(), flo[rows].copy()
        for _ in range(48):
            mid = 0.5 * (lo_t + hi_t)
            fm = rows_cubic(rows, mid)
            left = np.sign(fm) == np.sign(fl)
            lo_t, fl = np.where(left, mid, lo_t), np.where(left, fm, fl)
            hi_t = np.where(left, hi_t, mid)
        tm = 0.5 * (lo_t + hi_t)
        q = [p[rows, 0] + tm[:, None] * d[rows, 0] for p, d in zip(p0, dp)]
        hit[rows] |= _closest_segments(q[0], q[1], q[2], q[3])[0] < touch
    return int(hit.sum())
