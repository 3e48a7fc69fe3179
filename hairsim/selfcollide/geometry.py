"""Geometry of the self-collision filter, on 3-vectors as tuples (no allocation): closest
points of triangles and segments (Ericson, Real-Time Collision Detection, 5.1.5 and 5.1.9)
and the times four moving points are coplanar (Bridson et al. 2002, 6.4)."""

from __future__ import annotations

import numpy as np

from .._jit import njit

BISECTIONS = 48  # of each bracket of a coplanarity time


# -- 3-vectors as tuples (no allocation) -----------------------------------------------------
@njit(inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(inline="always")
def _scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(inline="always")
def _row(x, i):
    return (x[i, 0], x[i, 1], x[i, 2])


@njit(inline="always")
def _at(x0, u, i, s):
    """x0[i] + s u[i]: particle i after s seconds of the substep's motion."""
    return (x0[i, 0] + s * u[i, 0], x0[i, 1] + s * u[i, 1], x0[i, 2] + s * u[i, 2])


@njit(inline="always")
def _clamp01(s):
    return min(max(s, 0.0), 1.0)


@njit(inline="always")
def _unit(a):
    length = np.sqrt(_dot(a, a))
    if length == 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return _scale(a, 1.0 / length), length


# -- closest points (Ericson, Real-Time Collision Detection, 5.1.5 and 5.1.9) ----------------
@njit(inline="always")
def _edge_region(v, p, q):
    """Ericson's test of an edge's Voronoi region: (whether it holds: v <= 0, p >= 0 and
    q <= 0, the closest point's parameter p / (p - q) along the edge)."""
    if v <= 0.0 and p >= 0.0 and q <= 0.0:
        return True, p / (p - q)
    return False, 0.0


@njit(inline="always")
def closest_on_triangle(p, a, b, c):
    """Barycentric weights (wa, wb, wc) of the point of triangle abc closest to p."""
    ab, ac = _sub(b, a), _sub(c, a)
    ap, bp, cp = _sub(p, a), _sub(p, b), _sub(p, c)
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0  # vertex a
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0  # vertex b
    vc = d1 * d4 - d3 * d2
    ok, s = _edge_region(vc, d1, d3)
    if ok:
        return 1.0 - s, s, 0.0  # edge ab
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0  # vertex c
    vb = d5 * d2 - d1 * d6
    ok, s = _edge_region(vb, d2, d6)
    if ok:
        return 1.0 - s, 0.0, s  # edge ac
    va = d3 * d6 - d5 * d4
    ok, s = _edge_region(va, d4 - d3, d6 - d5)
    if ok:
        return 0.0, 1.0 - s, s  # edge bc
    den = va + vb + vc
    if den <= 0.0:  # degenerate triangle
        return 1.0, 0.0, 0.0
    sb, sc = vb / den, vc / den
    return 1.0 - sb - sc, sb, sc


@njit(inline="always")
def closest_on_segments(p1, q1, p2, q2):
    """Parameters (s, t) of the closest points p1 + s (q1 - p1) and p2 + t (q2 - p2)."""
    d1, d2, r = _sub(q1, p1), _sub(q2, p2), _sub(p1, p2)
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    tiny = 1e-30
    if a <= tiny and e <= tiny:
        return 0.0, 0.0
    if a <= tiny:
        return 0.0, _clamp01(f / e)
    c = _dot(d1, r)
    if e <= tiny:
        return _clamp01(-c / a), 0.0
    b = _dot(d1, d2)
    den = a * e - b * b
    s = _clamp01((b * f - c * e) / den) if den > 1e-12 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        return _clamp01(-c / a), 0.0
    if t > 1.0:
        return _clamp01((b - c) / a), 1.0
    return s, t


@njit(inline="always")
def _lerp(a, b, s):
    return (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2]))


@njit(inline="always")
def _tri_point(a, b, c, wa, wb, wc):
    return (wa * a[0] + wb * b[0] + wc * c[0], wa * a[1] + wb * b[1] + wc * c[1], wa * a[2] + wb * b[2] + wc * c[2])


@njit
def point_triangle_distance(p, a, b, c):
    wa, wb, wc = closest_on_triangle(p, a, b, c)
    d = _sub(p, _tri_point(a, b, c, wa, wb, wc))
    return np.sqrt(_dot(d, d))


@njit
def segment_distance(p1, q1, p2, q2):
    s, t = closest_on_segments(p1, q1, p2, q2)
    d = _sub(_lerp(p1, q1, s), _lerp(p2, q2, t))
    return np.sqrt(_dot(d, d))


# -- coplanarity times: the roots in [0, 1] of a cubic ---------------------------------------
@njit(inline="always")
def _cubic(c0, c1, c2, c3, t):
    return ((c3 * t + c2) * t + c1) * t + c0


@njit
def coplanar_times(e1, d1, e2, d2, e3, d3, out):
    """The times t in [0, 1] where (e1 + t d1) x (e2 + t d2) . (e3 + t d3) = 0, ascending,
    into ``out[:4]`` (``out`` (8,): its tail is scratch); returns how many. Brackets between the cubic's turning points are
    bisected; an identically zero cubic (coplanar motion) reports t = 0, 1/2 and 1."""
    x12 = _cross(e1, e2)
    m12 = _add(_cross(d1, e2), _cross(e1, d2))
    dd = _cross(d1, d2)
    c0 = _dot(x12, e3)
    c1 = _dot(m12, e3) + _dot(x12, d3)
    c2 = _dot(dd, e3) + _dot(m12, d3)
    c3 = _dot(dd, d3)
    scale = abs(c0) + abs(c1) + abs(c2) + abs(c3)
    if scale == 0.0:
        out[0], out[1], out[2] = 0.0, 0.5, 1.0
        return 3
    # turning points: 3 c3 t^2 + 2 c2 t + c1 = 0
    knots = out[4:]
    knots[0] = 0.0
    k = 1
    qa, qb, qc = 3.0 * c3, 2.0 * c2, c1
    if abs(qa) > 1e-14 * scale:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            sq = np.sqrt(disc)
            r1, r2 = (-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)
            if r1 > r2:
                r1, r2 = r2, r1
            if 0.0 < r1 < 1.0:
                knots[k] = r1
                k += 1
            if 0.0 < r2 < 1.0 and r2 > knots[k - 1]:
                knots[k] = r2
                k += 1
    elif abs(qb) > 1e-14 * scale:
        r = -qc / qb
        if 0.0 < r < 1.0:
            knots[k] = r
            k += 1
    knots[k] = 1.0
    k += 1
    count = 0
    for q in range(k - 1):
        lo, hi = knots[q], knots[q + 1]
        flo, fhi = _cubic(c0, c1, c2, c3, lo), _cubic(c0, c1, c2, c3, hi)
        if flo == 0.0:
            root = lo
        elif fhi == 0.0:
            root = hi
        elif (flo < 0.0) != (fhi < 0.0):
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                fm = _cubic(c0, c1, c2, c3, mid)
                if (fm < 0.0) == (flo < 0.0):
                    lo, flo = mid, fm
                else:
                    hi = mid
            root = 0.5 * (lo + hi)
        else:
            continue
        if count == 0 or root > out[count - 1]:
            out[count] = root
            count += 1
    return count
