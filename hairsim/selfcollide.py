"""Self-collision of cloth and hair: a velocity filter after each substep, or each block
of substeps (Bridson, Fedkiw & Anderson 2002, "Robust Treatment of Collisions, Contact and
Friction for Cloth Animation", sections 6-7: the collision step of the explicit
integrators is ``[simulation] self_collision_dt``, 2 ms by default), in njit.

Every substep (or block of them, of length h) ends with a candidate motion: each particle
goes from x0 (the start) to x1 (after the integrator, strain limits, scripts and
colliders), at the average velocity u = (x1 - x0) / h. The filter changes u (and the end velocity v by the same amount) in
three stages, and sets x1 = x0 + h u:

1. Proximity (repulsion and friction). For every vertex-triangle and edge-edge pair of
   the self-colliding objects, with closest points at x0 a distance d apart along n,
   the relative normal velocity u_n is raised to at least (thickness - d) / h if d >=
   thickness (they may approach to the thickness, no closer), and to PUSH (thickness -
   d) / h if they are closer (a tenth of the overlap is recovered per substep). The
   impulse is shared by the four particles in proportion to their barycentric weights
   and inverse masses, so momentum is conserved; Coulomb friction takes up to mu times
   the normal change off the relative tangential velocity (Bridson's 7.2).
2. Continuous collision detection (Bridson's 6.4 and 7.1). Each pair's linear motion is
   tested for the times the four points are coplanar (a cubic in t, roots bracketed
   between its turning points and bisected); at a root where the points touch (within
   TOUCH x thickness) the pair is given a relative normal velocity of SEPARATE x
   thickness / h along the normal at that time. Passes repeat until no pair collides,
   at most CCD_PASSES times.
3. Impact zones (Provot 1997, Bridson's 7.4), the fail-safe: particles of pairs still
   colliding are merged into zones (union-find), and each zone moves with its members'
   mass-weighted mean velocity (a nailed member's velocity, if it has one). A zone
   moves as one translation, so its members cannot cross each other; zones grow until
   nothing collides. (Provot's zones move rigidly, with rotation; a translation is
   exact under linear motion, at the cost of the zone's spin.)

If the motion over the substep starts free of intersections, it ends free of them:
triangle meshes in linear motion can only begin to intersect at a vertex-face or an
edge-edge contact, and stage 3 ends with none. Pairs of one object whose rest distance
is under their thickness (mesh neighbours) never collide.

Broad phase: a spatial hash of the swept, thickness-inflated boxes, with cells as large
as the largest box, rebuilt for every pass; each overlapping pair is reported once (from
the cell of its overlap's lowest corner). Everything runs serially in index order, so
results are the same at any thread count.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._jit import njit

PUSH = 0.1  # of the overlap recovered per substep (Bridson's repulsion bound)
SEPARATE = 0.01  # x thickness / h: the separating normal velocity a collision impulse leaves
TOUCH = 1e-3  # x thickness: points closer than this at a coplanar time are in contact
CCD_PASSES = 24
ZONE_PASSES = 256
BISECTIONS = 48


class SelfContactPacked(NamedTuple):
    points: np.ndarray  # (P,) int64 colliding vertices
    point_obj: np.ndarray  # (P,) int64 object of each
    point_half: np.ndarray  # (P,) [m] half its object's thickness
    point_mu: np.ndarray  # (P,) Coulomb coefficient
    point_rest: np.ndarray  # (P, 3) [m] rest position
    tris: np.ndarray  # (T, 3) int64
    tri_obj: np.ndarray
    tri_half: np.ndarray
    tri_mu: np.ndarray
    tri_rest: np.ndarray  # (T, 3, 3)
    edges: np.ndarray  # (E, 2) int64 (cloth edges and hair segments)
    edge_obj: np.ndarray
    edge_half: np.ndarray
    edge_mu: np.ndarray
    edge_rest: np.ndarray  # (E, 2, 3)
    interval: float  # [s] the longest motion filtered as one (a block of substeps)


def empty() -> SelfContactPacked:
    z, zi = np.zeros(0), np.zeros(0, np.int64)
    return SelfContactPacked(zi, zi, z, z, np.zeros((0, 3)), np.zeros((0, 3), np.int64), zi, z, z,
                             np.zeros((0, 3, 3)), np.zeros((0, 2), np.int64), zi, z, z, np.zeros((0, 2, 3)), 0.0)


def _unique_edges(tris: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0) if len(e) else np.zeros((0, 2), np.int64)


def pack(objects, x_rest: np.ndarray, interval: float = 0.0) -> SelfContactPacked:
    """The packed self-contact of ``objects``: (triangles (T, 3), segments (S, 2), thickness
    [m], friction) per object, in global particle indices; ``x_rest`` (n, 3) the rest
    positions; ``interval`` [s] the longest block of substeps filtered as one (0: every
    substep)."""
    if not objects:
        return empty()
    pts, tri, edg = [], [], []
    for k, (tris, segs, thickness, mu) in enumerate(objects):
        tris = np.asarray(tris, np.int64).reshape(-1, 3)
        edges = np.unique(np.concatenate([_unique_edges(tris), np.sort(np.asarray(segs, np.int64).reshape(-1, 2),
                                                                       axis=1)]), axis=0)
        p = np.unique(np.concatenate([tris.ravel(), edges.ravel()]))
        half = 0.5 * float(thickness)
        pts.append((p, np.full(len(p), k), np.full(len(p), half), np.full(len(p), float(mu))))
        tri.append((tris, np.full(len(tris), k), np.full(len(tris), half), np.full(len(tris), float(mu))))
        edg.append((edges, np.full(len(edges), k), np.full(len(edges), half), np.full(len(edges), float(mu))))

    def cat(parts, j, dtype, shape):
        arrays = [np.asarray(q[j], dtype).reshape((-1,) + shape) for q in parts]
        return np.ascontiguousarray(np.concatenate(arrays))

    points, tris, edges = cat(pts, 0, np.int64, ()), cat(tri, 0, np.int64, (3,)), cat(edg, 0, np.int64, (2,))
    x_rest = np.asarray(x_rest, dtype=np.float64)
    return SelfContactPacked(points, cat(pts, 1, np.int64, ()), cat(pts, 2, np.float64, ()), cat(pts, 3, np.float64, ()),
                             np.ascontiguousarray(x_rest[points]),
                             tris, cat(tri, 1, np.int64, ()), cat(tri, 2, np.float64, ()), cat(tri, 3, np.float64, ()),
                             np.ascontiguousarray(x_rest[tris]),
                             edges, cat(edg, 1, np.int64, ()), cat(edg, 2, np.float64, ()),
                             cat(edg, 3, np.float64, ()), np.ascontiguousarray(x_rest[edges]), float(interval))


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


# -- closest points (Ericson, Real-Time Collision Detection, 5.1.5 and 5.1.9) ----------------
@njit(inline="always")
def closest_on_triangle(p, a, b, c):
    """Barycentric weights (wa, wb, wc) of the point of triangle abc closest to p."""
    ab, ac, ap = _sub(b, a), _sub(c, a), _sub(p, a)
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0
    bp = _sub(p, b)
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        return 1.0 - s, s, 0.0
    cp = _sub(p, c)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        s = d2 / (d2 - d6)
        return 1.0 - s, 0.0, s
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - s, s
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


# -- broad phase -----------------------------------------------------------------------------
@njit(inline="always")
def _hash(ix, iy, iz, mask):
    return ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & mask


@njit
def overlapping(lo_a, hi_a, lo_b, hi_b, same):
    """Pairs (i, j) of boxes a_i and b_j that overlap, each once, in order of i (a fixed
    order: impulses are applied in it); with ``same`` (a is b) only i < j."""
    na, nb = lo_a.shape[0], lo_b.shape[0]
    pairs = np.empty((max(16, 4 * (na + nb)), 2), np.int64)
    if na == 0 or nb == 0:
        return pairs[:0]
    cell = 0.0
    for i in range(na):
        for c in range(3):
            cell = max(cell, hi_a[i, c] - lo_a[i, c])
    for j in range(nb):
        for c in range(3):
            cell = max(cell, hi_b[j, c] - lo_b[j, c])
    if not cell > 0.0:
        cell = 1.0
    inv = 1.0 / cell
    # bucket the b boxes by cell (each covers at most 2 x 2 x 2 cells)
    entries = 0
    for j in range(nb):
        n_cells = 1
        for c in range(3):
            n_cells *= int(np.floor(hi_b[j, c] * inv)) - int(np.floor(lo_b[j, c] * inv)) + 1
        entries += n_cells
    size = 1
    while size < 2 * entries:
        size *= 2
    mask = size - 1
    start = np.zeros(size + 1, np.int64)
    for j in range(nb):
        for ix in range(int(np.floor(lo_b[j, 0] * inv)), int(np.floor(hi_b[j, 0] * inv)) + 1):
            for iy in range(int(np.floor(lo_b[j, 1] * inv)), int(np.floor(hi_b[j, 1] * inv)) + 1):
                for iz in range(int(np.floor(lo_b[j, 2] * inv)), int(np.floor(hi_b[j, 2] * inv)) + 1):
                    start[_hash(ix, iy, iz, mask) + 1] += 1
    for s in range(size):
        start[s + 1] += start[s]
    fill = start[:-1].copy()
    item = np.empty(entries, np.int64)
    where = np.empty((entries, 3), np.int64)
    for j in range(nb):
        for ix in range(int(np.floor(lo_b[j, 0] * inv)), int(np.floor(hi_b[j, 0] * inv)) + 1):
            for iy in range(int(np.floor(lo_b[j, 1] * inv)), int(np.floor(hi_b[j, 1] * inv)) + 1):
                for iz in range(int(np.floor(lo_b[j, 2] * inv)), int(np.floor(hi_b[j, 2] * inv)) + 1):
                    s = _hash(ix, iy, iz, mask)
                    item[fill[s]] = j
                    where[fill[s], 0], where[fill[s], 1], where[fill[s], 2] = ix, iy, iz
                    fill[s] += 1
    count = 0
    for i in range(na):
        for ix in range(int(np.floor(lo_a[i, 0] * inv)), int(np.floor(hi_a[i, 0] * inv)) + 1):
            for iy in range(int(np.floor(lo_a[i, 1] * inv)), int(np.floor(hi_a[i, 1] * inv)) + 1):
                for iz in range(int(np.floor(lo_a[i, 2] * inv)), int(np.floor(hi_a[i, 2] * inv)) + 1):
                    s = _hash(ix, iy, iz, mask)
                    for e in range(start[s], start[s + 1]):
                        j = item[e]
                        if (same and j <= i) or where[e, 0] != ix or where[e, 1] != iy or where[e, 2] != iz:
                            continue
                        lo0, lo1, lo2 = max(lo_a[i, 0], lo_b[j, 0]), max(lo_a[i, 1], lo_b[j, 1]), \
                            max(lo_a[i, 2], lo_b[j, 2])
                        if lo0 > min(hi_a[i, 0], hi_b[j, 0]) or lo1 > min(hi_a[i, 1], hi_b[j, 1]) or \
                                lo2 > min(hi_a[i, 2], hi_b[j, 2]):
                            continue
                        # report from the cell of the overlap's lowest corner only
                        if int(np.floor(lo0 * inv)) != ix or int(np.floor(lo1 * inv)) != iy or \
                                int(np.floor(lo2 * inv)) != iz:
                            continue
                        if count == pairs.shape[0]:
                            grown = np.empty((2 * count, 2), np.int64)
                            grown[:count] = pairs
                            pairs = grown
                        pairs[count, 0], pairs[count, 1] = i, j
                        count += 1
    return pairs[:count]


# -- impulses --------------------------------------------------------------------------------
@njit(inline="always")
def _relative(u, ids, w):
    r0, r1, r2 = 0.0, 0.0, 0.0
    for q in range(4):
        i = ids[q]
        r0 += w[q] * u[i, 0]
        r1 += w[q] * u[i, 1]
        r2 += w[q] * u[i, 2]
    return (r0, r1, r2)


@njit
def _impulse(u, v, inv_mass, ids, w, n, dvn, mu):
    """Raise the relative velocity sum_q w_q u_q along n by dvn (> 0), with Coulomb
    friction on its tangential part, by an impulse shared in proportion to w_q / m_q."""
    den = 0.0
    for q in range(4):
        den += w[q] * w[q] * inv_mass[ids[q]]
    if den == 0.0:
        return False
    rel = _relative(u, ids, w)
    vn = _dot(rel, n)
    vt = _sub(rel, _scale(n, vn))
    speed = np.sqrt(_dot(vt, vt))
    keep = max(1.0 - mu * dvn / speed, 0.0) if speed > 0.0 else 1.0
    change = _add(_scale(n, dvn), _scale(vt, keep - 1.0))
    for q in range(4):
        i = ids[q]
        s = w[q] * inv_mass[i] / den
        for c in range(3):
            u[i, c] += s * change[c]
            v[i, c] += s * change[c]
    return True


@njit(inline="always")
def _unit(a):
    length = np.sqrt(_dot(a, a))
    if length == 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return _scale(a, 1.0 / length), length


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
def _shares_pt(sc, k, j):
    p = sc.points[k]
    return p == sc.tris[j, 0] or p == sc.tris[j, 1] or p == sc.tris[j, 2]


@njit(inline="always")
def _shares_ee(sc, k, j):
    a0, a1, b0, b1 = sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]
    return a0 == b0 or a0 == b1 or a1 == b0 or a1 == b1


@njit(inline="always")
def _reach(u, ids, w, n, h):
    """How far the pair's gap can close along n over the substep (at most)."""
    s = 0.0
    for q in range(4):
        i = ids[q]
        s += abs(w[q]) * np.sqrt(u[i, 0] * u[i, 0] + u[i, 1] * u[i, 1] + u[i, 2] * u[i, 2])
    return h * s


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
def _repel(ids, w, d, n, thick, mu, u, v, inv_mass, h):
    """Stage 1 for one pair."""
    rel = _relative(u, ids, w)
    vn = _dot(rel, n)
    if d == 0.0 and vn > 0.0:  # touching with no side known: push against the approach
        n = _scale(n, -1.0)
        vn = -vn
    target = (thick - d) / h if d >= thick else PUSH * (thick - d) / h
    if vn >= target:
        return
    _impulse(u, v, inv_mass, ids, w, n, target - vn, mu)


@njit
def _proximity(sc, pt_pairs, ee_pairs, x0, u, v, inv_mass, h):
    for q in range(pt_pairs.shape[0]):
        k, j = pt_pairs[q, 0], pt_pairs[q, 1]
        if not _boxes_meet(x0, u, h, (sc.points[k], sc.tris[j, 0], sc.tris[j, 1], sc.tris[j, 2]), 1,
                           sc.point_half[k], sc.tri_half[j]):
            continue
        ids, w, d, n = _point_triangle(sc, k, j, x0)
        thick = sc.point_half[k] + sc.tri_half[j]
        if d < thick + _reach(u, ids, w, n, h):
            _repel(ids, w, d, n, thick, 0.5 * (sc.point_mu[k] + sc.tri_mu[j]), u, v, inv_mass, h)
    for q in range(ee_pairs.shape[0]):
        k, j = ee_pairs[q, 0], ee_pairs[q, 1]
        if not _boxes_meet(x0, u, h, (sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1]), 2,
                           sc.edge_half[k], sc.edge_half[j]):
            continue
        ids, w, d, n = _edge_edge(sc, k, j, x0)
        thick = sc.edge_half[k] + sc.edge_half[j]
        if d < thick + _reach(u, ids, w, n, h):
            _repel(ids, w, d, n, thick, 0.5 * (sc.edge_mu[k] + sc.edge_mu[j]), u, v, inv_mass, h)


# -- the candidate pairs: a Verlet list with a skin ------------------------------------------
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
        raw = overlapping(lo_p, hi_p, lo_t, hi_t, False)
        keep = np.zeros(raw.shape[0], np.bool_)
        for q in range(raw.shape[0]):
            k, j = raw[q, 0], raw[q, 1]
            keep[q] = not (_shares_pt(sc, k, j) or _rest_close_pt(sc, k, j, sc.point_half[k] + sc.tri_half[j]))
        pt = _canonical(raw[keep])
    ee = np.zeros((0, 2), np.int64)
    if ned > 1:
        lo_e, hi_e = _static_boxes(xlo, xhi, sc.edges, sc.edge_half, pad)
        raw = overlapping(lo_e, hi_e, lo_e, hi_e, True)
        keep = np.zeros(raw.shape[0], np.bool_)
        for q in range(raw.shape[0]):
            k, j = raw[q, 0], raw[q, 1]
            keep[q] = not (_shares_ee(sc, k, j) or _rest_close_ee(sc, k, j, sc.edge_half[k] + sc.edge_half[j]))
        ee = _canonical(raw[keep])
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


@njit
def _collisions(sc, pt_pairs, ee_pairs, x0, u, v, inv_mass, h, respond, hits):
    """One pass of continuous detection; with ``respond`` each colliding pair gets its
    separating impulse. The particles of the pairs that needed one are appended to
    ``hits`` (k, 4) (grown as needed); returns (hits, count)."""
    roots = np.empty(8)
    count = 0
    for family in range(2):
        pairs = pt_pairs if family == 0 else ee_pairs
        for q in range(pairs.shape[0]):
            k, j = pairs[q, 0], pairs[q, 1]
            # only pairs whose swept boxes come within the touching distance can touch
            if family == 0:
                ids = (sc.points[k], sc.tris[j, 0], sc.tris[j, 1], sc.tris[j, 2])
                if not _boxes_meet(x0, u, h, ids, 1, TOUCH * sc.point_half[k], TOUCH * sc.tri_half[j]):
                    continue
                hit, tc, w, n = _ccd_point_triangle(sc, k, j, x0, u, h, roots)
                thick = sc.point_half[k] + sc.tri_half[j]
                mu = 0.5 * (sc.point_mu[k] + sc.tri_mu[j])
            else:
                ids = (sc.edges[k, 0], sc.edges[k, 1], sc.edges[j, 0], sc.edges[j, 1])
                if not _boxes_meet(x0, u, h, ids, 2, TOUCH * sc.edge_half[k], TOUCH * sc.edge_half[j]):
                    continue
                hit, tc, w, n = _ccd_edge_edge(sc, k, j, x0, u, h, roots)
                thick = sc.edge_half[k] + sc.edge_half[j]
                mu = 0.5 * (sc.edge_mu[k] + sc.edge_mu[j])
            if not hit:
                continue
            vn = _dot(_relative(u, ids, w), n)
            target = SEPARATE * thick / h
            if vn >= target:
                continue  # touching and already parting
            if respond:
                _impulse(u, v, inv_mass, ids, w, n, target - vn, mu)
            if count == hits.shape[0]:
                grown = np.empty((2 * count, 4), np.int64)
                grown[:count] = hits
                hits = grown
            for r in range(4):
                hits[count, r] = ids[r]
            count += 1
    return hits, count


@njit
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit
def _zones(sc, lists, x0, u, v, inv_mass, h, hits, count):
    """Stage 3: merge colliding particles into zones that move as one, until none collide.
    Returns (the lists, the passes taken: ZONE_PASSES + 1 if it gave up)."""
    n = x0.shape[0]
    parent = np.arange(n)
    pts = sc.points
    for sweep in range(ZONE_PASSES):
        for q in range(count):
            r0 = _find(parent, hits[q, 0])
            for r in range(1, 4):
                rr = _find(parent, hits[q, r])
                if rr != r0:
                    lo, hi = min(r0, rr), max(r0, rr)
                    parent[hi] = lo
                    r0 = lo
        mass, mom, pinned, pinned_u = np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
        for k in range(pts.shape[0]):
            i = pts[k]
            root = _find(parent, i)
            if inv_mass[i] == 0.0:
                pinned[root] += 1.0
                for c in range(3):
                    pinned_u[root, c] += u[i, c]
            else:
                mass[root] += 1.0 / inv_mass[i]
                for c in range(3):
                    mom[root, c] += u[i, c] / inv_mass[i]
        for k in range(pts.shape[0]):
            i = pts[k]
            root = _find(parent, i)
            if inv_mass[i] == 0.0 or pinned[root] + mass[root] == 0.0:
                continue
            for c in range(3):
                target = pinned_u[root, c] / pinned[root] if pinned[root] > 0.0 else mom[root, c] / mass[root]
                v[i, c] += target - u[i, c]
                u[i, c] = target
        lists = _valid(sc, lists, x0, u, h)
        hits, count = _collisions(sc, lists[0], lists[1], x0, u, v, inv_mass, h, False, hits)
        if count == 0:
            return lists, sweep + 1
    return lists, ZONE_PASSES + 1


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


@njit
def resolve(sc, lists, x0, x, v, inv_mass, h, stats):
    """The filter over one substep of length h: x0 the start positions, x and v the
    candidate end positions and velocities (both changed in place); ``lists`` the
    candidate pairs (from ``no_lists`` or the previous substep). Returns the lists for the
    next substep. ``stats`` (3,) accumulates the passes of continuous detection that found
    collisions, the impact-zone passes and the substeps whose zones gave up. The result
    does not depend on when the lists were built: every pair is tested against the swept
    boxes, and pairs are taken in sorted order."""
    pts = sc.points
    if pts.shape[0] == 0 or h <= 0.0:
        return lists
    u = np.zeros_like(x)
    for k in range(pts.shape[0]):
        i = pts[k]
        for c in range(3):
            u[i, c] = (x[i, c] - x0[i, c]) / h
            if not np.isfinite(u[i, c]):
                return no_lists()  # a blown-up state: the run's checks stop it
    lists = _valid(sc, lists, x0, u, h)
    _proximity(sc, lists[0], lists[1], x0, u, v, inv_mass, h)
    hits = np.empty((64, 4), np.int64)
    count = 0
    for _ in range(CCD_PASSES):
        lists = _valid(sc, lists, x0, u, h)
        hits, count = _collisions(sc, lists[0], lists[1], x0, u, v, inv_mass, h, True, hits)
        if count == 0:
            break
        stats[0] += 1.0
    if count > 0:
        lists = _valid(sc, lists, x0, u, h)
        hits, count = _collisions(sc, lists[0], lists[1], x0, u, v, inv_mass, h, False, hits)
        if count > 0:
            lists, passes = _zones(sc, lists, x0, u, v, inv_mass, h, hits, count)
            stats[1] += passes
            if passes > ZONE_PASSES:
                stats[2] += 1.0
    for k in range(pts.shape[0]):
        i = pts[k]
        for c in range(3):
            x[i, c] = x0[i, c] + h * u[i, c]
    return lists
