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


def crossings(x0: np.ndarray, x1: np.ndarray, segs: np.ndarray, group: np.ndarray, reach: float,
              touch: float) -> int:
    """Pairs of segments of different groups that pass through each other when every
    particle moves on the straight line from x0 to x1: at a time the four ends are
    coplanar (the real roots of the cubic, by numpy from four samples) the segments are
    closer than ``touch``. Only pairs within ``reach`` at x0 are tested."""
    pairs, _, _, _ = segment_pairs_distance(x0, segs, group, reach)
    if not len(pairs):
        return 0
    a0, a1, b0, b1 = segs[pairs[:, 0], 0], segs[pairs[:, 0], 1], segs[pairs[:, 1], 0], segs[pairs[:, 1], 1]
    at = lambda i, t: x0[i] + t * (x1[i] - x0[i])  # noqa: E731
    ts = np.array([0.0, 1 / 3, 2 / 3, 1.0])
    f = np.stack([np.einsum("ij,ij->i", np.cross(at(a1, t) - at(a0, t), at(b1, t) - at(b0, t)), at(b0, t) - at(a0, t))
                  for t in ts], axis=1)
    coeffs = np.linalg.solve(np.vander(ts, 4), f.T).T
    count = 0
    for k in range(len(pairs)):
        c = coeffs[k]
        if not np.any(c):
            continue
        roots = np.roots(np.trim_zeros(c, "f"))
        for t in roots[(np.abs(roots.imag) < 1e-9) & (roots.real >= 0) & (roots.real <= 1)].real:
            d = _closest_segments(at(a0[k:k + 1], t), at(a1[k:k + 1], t), at(b0[k:k + 1], t), at(b1[k:k + 1], t))[0]
            if d[0] < touch:
                count += 1
                break
    return count
