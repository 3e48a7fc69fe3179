"""One pair of self-colliding primitives (a point and a triangle, or two edges): the
closest points and normal at the start of the substep, and the first time in it that the
four points touch (continuous collision detection, Bridson et al. 2002, 6.4)."""

from __future__ import annotations

from .._jit import njit
from .geometry import (_at, _cross, _dot, _lerp, _row, _scale, _sub, _tri_point, _unit, closest_on_segments,
                       closest_on_triangle, coplanar_times)

TOUCH = 1e-3  # x thickness: points closer than this at a coplanar time are in contact


@njit(inline="always")
def _relative(u, ids, w):
    r0, r1, r2 = 0.0, 0.0, 0.0
    for q in range(4):
        i = ids[q]
        r0 += w[q] * u[i, 0]
        r1 += w[q] * u[i, 1]
        r2 += w[q] * u[i, 2]
    return (r0, r1, r2)


@njit(inline="always")
def _members(sc, family, k, j):
    """(particles, how many of them are the first primitive's, its half thickness, the
    other's, the pair's friction) of pair (k, j): point k and triangle j (family 0), or
    edges k and j (family 1)."""
    if family == 0:
        return ((sc.points[k], sc.tris[j, 0], sc.tris[j, 1], sc.tris[j, 2]), 1, sc.point_half[k], sc.tri_half[j],
                0.5 * (sc.point_mu[k] + sc.tri_mu[j]))
    return ((sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]), 2, sc.edge_half[k], sc.edge_half[j],
            0.5 * (sc.edge_mu[k] + sc.edge_mu[j]))


@njit
def _point_triangle(sc, k, j, x0):
    """The pair of point k and triangle j at x0: (ids, weights, distance, the normal from
    the triangle to the point)."""
    p, a, b, c = sc.points[k], sc.tris[j, 0], sc.tris[j, 1], sc.tris[j, 2]
    ids = (p, a, b, c)
    xp, xa, xb, xc = _row(x0, p), _row(x0, a), _row(x0, b), _row(x0, c)
    wa, wb, wc = closest_on_triangle(xp, xa, xb, xc)
    n, d = _unit(_sub(xp, _tri_point(xa, xb, xc, wa, wb, wc)))
    if d == 0.0:
        n, _ = _unit(_cross(_sub(xb, xa), _sub(xc, xa)))
    return ids, (1.0, -wa, -wb, -wc), d, n


@njit
def _edge_edge(sc, k, j, x0):
    a0, a1, b0, b1 = sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]
    ids = (a0, a1, b0, b1)
    pa0, pa1, pb0, pb1 = _row(x0, a0), _row(x0, a1), _row(x0, b0), _row(x0, b1)
    s, t = closest_on_segments(pa0, pa1, pb0, pb1)
    n, d = _unit(_sub(_lerp(pa0, pa1, s), _lerp(pb0, pb1, t)))
    if d == 0.0:
        n, _ = _unit(_cross(_sub(pa1, pa0), _sub(pb1, pb0)))
    return ids, (1.0 - s, s, t - 1.0, -t), d, n


@njit(inline="always")
def _oriented(n, n0, side, u, ids, w):
    """The contact normal n (at the time of contact) pointed the way the pair's relative
    position sum_q w_q x_q started, which is side . n0 along the start normal n0; if they
    started coplanar, against their approach."""
    start = _dot(side, n0)
    if start != 0.0 and _dot(n, n0) != 0.0:
        if (start > 0.0) != (_dot(n, n0) > 0.0):
            return _scale(n, -1.0)
        return n
    if _dot(_relative(u, ids, w), n) > 0.0:
        return _scale(n, -1.0)
    return n


@njit
def _ccd_point_triangle(sc, k, j, x0, u, h, roots):
    """(collides, time, weights, normal) of point k and triangle j over the substep."""
    p, a, b, c = sc.points[k], sc.tris[j, 0], sc.tris[j, 1], sc.tris[j, 2]
    none = (False, 0.0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    thick = sc.point_half[k] + sc.tri_half[j]
    xa, ua = _row(x0, a), _scale(_row(u, a), h)
    e1, d1 = _sub(_row(x0, b), xa), _sub(_scale(_row(u, b), h), ua)
    e2, d2 = _sub(_row(x0, c), xa), _sub(_scale(_row(u, c), h), ua)
    e3, d3 = _sub(_row(x0, p), xa), _sub(_scale(_row(u, p), h), ua)
    count = coplanar_times(e1, d1, e2, d2, e3, d3, roots)
    for r in range(count):
        s = roots[r] * h
        xp, xa_, xb, xc = _at(x0, u, p, s), _at(x0, u, a, s), _at(x0, u, b, s), _at(x0, u, c, s)
        wa, wb, wc = closest_on_triangle(xp, xa_, xb, xc)
        gap = _sub(xp, _tri_point(xa_, xb, xc, wa, wb, wc))
        if _dot(gap, gap) > (TOUCH * thick) ** 2:
            continue
        n, area = _unit(_cross(_sub(xb, xa_), _sub(xc, xa_)))
        if area == 0.0:
            continue
        w = (1.0, -wa, -wb, -wc)
        return True, roots[r], w, _oriented(n, _cross(e1, e2), e3, u, (p, a, b, c), w)
    return none


@njit
def _ccd_edge_edge(sc, k, j, x0, u, h, roots):
    a0, a1, b0, b1 = sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]
    none = (False, 0.0, (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    thick = sc.edge_half[k] + sc.edge_half[j]
    xa, ua = _row(x0, a0), _scale(_row(u, a0), h)
    xb, ub = _row(x0, b0), _scale(_row(u, b0), h)
    e1, d1 = _sub(_row(x0, a1), xa), _sub(_scale(_row(u, a1), h), ua)
    e2, d2 = _sub(_row(x0, b1), xb), _sub(_scale(_row(u, b1), h), ub)
    e3, d3 = _sub(xb, xa), _sub(ub, ua)
    count = coplanar_times(e1, d1, e2, d2, e3, d3, roots)
    for r in range(count):
        tau = roots[r] * h
        pa0, pa1, pb0, pb1 = _at(x0, u, a0, tau), _at(x0, u, a1, tau), _at(x0, u, b0, tau), _at(x0, u, b1, tau)
        s, t = closest_on_segments(pa0, pa1, pb0, pb1)
        gap = _sub(_lerp(pa0, pa1, s), _lerp(pb0, pb1, t))
        if _dot(gap, gap) > (TOUCH * thick) ** 2:
            continue
        w = (1.0 - s, s, t - 1.0, -t)
        # the direction they started apart in (between the closest points at the start):
        # for crossing edges it is their common normal, for nearly parallel ones (strands
        # side by side) the only direction that separates them
        xa0, xa1, xb0, xb1 = _row(x0, a0), _row(x0, a1), _row(x0, b0), _row(x0, b1)
        s0, t0 = closest_on_segments(xa0, xa1, xb0, xb1)
        n, size = _unit(_sub(_lerp(xa0, xa1, s0), _lerp(xb0, xb1, t0)))
        if size > 0.0:
            return True, roots[r], w, n
        n, size = _unit(_cross(_sub(pa1, pa0), _sub(pb1, pb0)))
        if size == 0.0:
            continue
        # (a - b) . n0 = -(b0 - a0) . n0 at the start: a starts on the side -e3 . n0
        return True, roots[r], w, _oriented(n, _cross(e1, e2), _scale(e3, -1.0), u, (a0, a1, b0, b1), w)
    return none
