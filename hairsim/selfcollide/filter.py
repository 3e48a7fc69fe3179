"""The self-collision filter over one substep (or block of substeps): proximity
impulses, continuous collision detection with separating impulses, and impact zones as
the fail-safe (the stages of the package docstring)."""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .broadphase import _boxes_meet, _valid, no_lists
from .geometry import _add, _dot, _scale, _sub
from .pairs import TOUCH, _ccd_edge_edge, _ccd_point_triangle, _edge_edge, _members, _point_triangle, _relative

PUSH = 0.1  # of the overlap recovered per substep (Bridson's repulsion bound)
SEPARATE = 0.01  # x thickness / h: the separating normal velocity a collision impulse leaves
CCD_PASSES = 24
ZONE_PASSES = 256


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
def _reach(u, ids, w, n, h):
    """How far the pair's gap can close along n over the substep (at most)."""
    s = 0.0
    for q in range(4):
        i = ids[q]
        s += abs(w[q]) * np.sqrt(u[i, 0] * u[i, 0] + u[i, 1] * u[i, 1] + u[i, 2] * u[i, 2])
    return h * s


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
    for family in range(2):
        pairs = pt_pairs if family == 0 else ee_pairs
        for q in range(pairs.shape[0]):
            k, j = pairs[q, 0], pairs[q, 1]
            ids, m, half_a, half_b, mu = _members(sc, family, k, j)
            if not _boxes_meet(x0, u, h, ids, m, half_a, half_b):
                continue
            ids, w, d, n = _point_triangle(sc, k, j, x0) if family == 0 else _edge_edge(sc, k, j, x0)
            thick = half_a + half_b
            if d < thick + _reach(u, ids, w, n, h):
                _repel(ids, w, d, n, thick, mu, u, v, inv_mass, h)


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
            ids, m, half_a, half_b, mu = _members(sc, family, k, j)
            # only pairs whose swept boxes come within the touching distance can touch
            if not _boxes_meet(x0, u, h, ids, m, TOUCH * half_a, TOUCH * half_b):
                continue
            if family == 0:
                hit, tc, w, n = _ccd_point_triangle(sc, k, j, x0, u, h, roots)
            else:
                hit, tc, w, n = _ccd_edge_edge(sc, k, j, x0, u, h, roots)
            thick = half_a + half_b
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
