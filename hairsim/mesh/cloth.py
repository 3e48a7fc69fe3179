"""Cloth: triangles become a network of springs calibrated from the fabric's moduli.

The fabric is a thin sheet with membrane stiffness: ``stretch_stiffness`` Y [N/m]
(Young's modulus times thickness) and ``shear_stiffness`` G [N/m], and bending rigidity
``bending_stiffness`` B [N m] (per unit width, the textile lab's B). A pair network obeys
Cauchy's relation c12 = c66, so the network's in-plane tensor is c11 = c22 =
(Y + sqrt(Y^2 + 4 G^2)) / 2, c12 = c66 = G: Young's modulus Y and shear modulus G are
exact, and the effective Poisson ratio is G / c11 (``poisson`` only derives G = Y /
(2 (1 + poisson)) when G is not given).

Rectangles (two right triangles sharing a hypotenuse, whichever way the diagonal runs)
get closed-form constants, so a grid's response does not depend on its triangulation:

* each side: half the cell's axis stiffness, (c11 - G hx^2/hy^2) hy/hx along x and
  (c22 - G hy^2/hx^2) hx/hy along y (a boundary side thus gets half an interior one's);
* both diagonals (the mesh edge and a crossing spring): G l^2 / (2 hx hy);
* bending: at both ends of each side shared by two cells, an edge-edge altitude spring
  between the line across the side (its two in-line neighbours) and the side itself,
  ks = 2 B s / l^3 (s the side, l the spacing across it): the discrete second
  difference, whose energy is B/2 kappa^2 per unit area;
* twist: an edge-edge altitude spring between the cell's diagonals, ks = 8 B / (hx hy).

Nailed particles clamp: a bending sample centred on a nailed particle between a nailed
and a free neighbour (the edge of a region held two rows deep) counts twice
(``Body.clamped_altitude``), so a strip held along an edge is a cantilever clamped at
that edge to second order; a single nailed row is a hinge.

Other triangles: the three edge springs fitted to the isotropic Cauchy tensor with
Young's modulus Y (shear then 3Y/8, which a triangle network cannot change), and bending
by an edge-edge altitude spring across each interior edge (the hinge, Grinspun et al.
2003's discrete-shell weight 3 |e|^2 / (A1 + A2)).

Every spring is damped in proportion, kd = damping x ks (``damping`` [s]). Masses: areal
density x area, a quarter of each rectangle and a third of each other triangle to each
vertex.
"""

from __future__ import annotations

import numpy as np

from .body import Body
from ..errors import MeshError
from ..forces import AltitudeSprings, Springs
from ..forces.altitude import EDGE_EDGE
from .mass import lump, triangle_areas
from .material import merge
from .roles import cloth_roles, tag
from .topology import Topology

DEFAULTS = dict(stretch_stiffness=2000.0, shear_stiffness=None, poisson=None, bending_stiffness=1e-5,
                damping=1e-5, air_drag=0.5)  # cotton (hairsim.mesh.material)


def _rectangles(x, tris):
    """Pairs of triangles that form rectangles: (k, 4) corners (a, b, c, d) in order around
    the cell, with a-c the shared diagonal."""
    half = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    opposite = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    key = np.sort(half, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key, opposite = key[order], opposite[order]
    same = np.all(key[1:] == key[:-1], axis=1)
    cells = []
    for k in np.flatnonzero(same):
        if (k + 2 < len(key) and same[k + 1]) or (k > 0 and same[k - 1]):
            continue  # non-manifold edge
        a, c = key[k]
        b, d = opposite[k], opposite[k + 1]
        ab, cb, ad, cd = x[b] - x[a], x[b] - x[c], x[d] - x[a], x[d] - x[c]
        scale = np.dot(ab, ab) + np.dot(ad, ad)
        if (abs(np.dot(ab, cb)) < 1e-9 * scale and abs(np.dot(ad, cd)) < 1e-9 * scale
                and np.dot(ab + cd, ab + cd) < 1e-18 * scale):  # right angles at b and d, a parallelogram
            cells.append((a, b, c, d))
    return np.asarray(cells, dtype=np.int64).reshape(-1, 4)


def _membrane(p):
    y = p["stretch_stiffness"]
    g = p["shear_stiffness"]
    if g is None:
        g = y / (2 * (1 + p["poisson"])) if p["poisson"] is not None else 3 * y / 8
    c11 = 0.5 * (y + np.sqrt(y * y + 4 * g * g))
    return c11, g


def _rectangle_terms(x, cells, c11, g, bend):
    """Spring and altitude terms of the rectangle cells (see the module docstring), and
    each altitude term's curvature stencil (centre, neighbour, neighbour; -1 for twist)."""
    springs, alt, stencil, sides = [], [], [], {}
    for a, b, c, d in cells:
        hx, hy = np.linalg.norm(x[b] - x[a]), np.linalg.norm(x[d] - x[a])
        kx = 0.5 * (c11 - g * hx * hx / (hy * hy)) * hy / hx
        ky = 0.5 * (c11 - g * hy * hy / (hx * hx)) * hx / hy
        if kx < 0 or ky < 0:
            raise ValueError(f"cells of aspect {max(hx / hy, hy / hx):.2f} cannot hold shear_stiffness {g:g} "
                             f"with stretch_stiffness this low; use squarer cells or a lower shear_stiffness")
        diag = g * (hx * hx + hy * hy) / (2 * hx * hy)
        springs += [(a, b, kx), (d, c, kx), (a, d, ky), (b, c, ky), (a, c, diag), (b, d, diag)]
        alt.append((a, c, b, d, 8 * bend / (hx * hy)))
        stencil.append((-1, -1, -1))
        for p, q, across_p, across_q in ((a, b, d, c), (b, c, a, d), (c, d, b, a), (d, a, c, b)):
            sides.setdefault((min(p, q), max(p, q)), []).append((p, across_p, q, across_q))
    for (p, q), both in sides.items():
        if len(both) != 2:
            continue
        (p1, ap1, q1, aq1), (p2, ap2, q2, aq2) = both
        across = dict(((p1, ap1), (q1, aq1)))
        other = dict(((p2, ap2), (q2, aq2)))
        s = np.linalg.norm(x[q] - x[p])
        for end, far in ((p, q), (q, p)):
            u, w = across[end], other[end]
            spacing = 0.5 * (np.linalg.norm(x[u] - x[end]) + np.linalg.norm(x[w] - x[end]))
            alt.append((u, w, end, far, 2 * bend * s / spacing ** 3))
            stencil.append((end, u, w))
    return springs, alt, stencil


def _triangle_terms(x, tris, y, bend):
    """Edge springs fitted per triangle to the isotropic Cauchy tensor (nu = 1/4, shear
    3Y/8) and hinge bending across interior edges, for triangles not in a rectangle."""
    mu = 3 * y / 8
    target = np.array([3 * mu, 0.0, mu, 0.0, 3 * mu])  # C1111, C1112, C1122, C1222, C2222
    springs, alt = [], []
    for tri in tris:
        p = x[tri]
        e1 = p[1] - p[0]
        n = np.cross(e1, p[2] - p[0])
        area = 0.5 * np.linalg.norm(n)
        u = e1 / np.linalg.norm(e1)
        v = np.cross(n / (2 * area), u)
        cols, pairs = [], []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            d = p[j] - p[i]
            length = np.linalg.norm(d)
            cx, cy = np.dot(d, u) / length, np.dot(d, v) / length
            cols.append(length ** 2 / area * np.array([cx ** 4, cx ** 3 * cy, cx ** 2 * cy ** 2, cx * cy ** 3, cy ** 4]))
            pairs.append((tri[i], tri[j]))
        k = np.clip(np.linalg.lstsq(np.array(cols).T, target, rcond=None)[0], 0.0, None)
        springs += [(i, j, ki) for (i, j), ki in zip(pairs, k)]
    areas = triangle_areas(x, tris)
    tri_of = {}
    for t, tri in enumerate(tris):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            tri_of.setdefault((min(tri[i], tri[j]), max(tri[i], tri[j])), []).append(t)
    for (a, b), ts in tri_of.items():
        if len(ts) != 2:
            continue
        c, d = [int(np.setdiff1d(tris[t], (a, b))[0]) for t in ts]
        e = x[b] - x[a]
        le = np.linalg.norm(e)
        hc = np.linalg.norm(np.cross(e, x[c] - x[a])) / le
        hd = np.linalg.norm(np.cross(e, x[d] - x[a])) / le
        lever = hc * hd / (hc + hd)  # the altitude per unit fold angle
        alt.append((a, b, c, d, 3 * bend * le * le / (areas[ts[0]] + areas[ts[1]]) / lever ** 2))
    return springs, alt


def _cells(x, tris):
    """(rectangles (k, 4), the triangles in no rectangle (t, 3))."""
    cells = _rectangles(x, tris)
    covered = set(map(tuple, np.sort(np.concatenate([cells[:, [0, 1, 2]], cells[:, [0, 2, 3]]]), axis=1).tolist()))
    rest = np.array([t for t in tris if tuple(sorted(t.tolist())) not in covered], dtype=np.int64).reshape(-1, 3)
    return cells, rest


def _masses(x, cells, rest, density, total):
    """Lumped masses: a quarter of each rectangle to each corner (so the diagonal's
    direction does not show), a third of each other triangle to each vertex."""
    areas = [np.linalg.norm(x[cells[:, 1]] - x[cells[:, 0]], axis=1) * np.linalg.norm(x[cells[:, 3]] - x[cells[:, 0]],
                                                                                      axis=1), triangle_areas(x, rest)]
    parts = [(cells, areas[0]), (rest, areas[1])]
    if total is not None:
        area = areas[0].sum() + areas[1].sum()
        if area <= 0:
            raise ValueError("cannot spread a total mass over cells of zero measure")
        density = float(total) / area
    return sum(lump(len(x), c, a, density=density) for c, a in parts)


def _network(x, cells, rest, p):
    """Springs (i, j, ks) merged per pair, edge-edge altitude terms (a, b, c, d, ks) and
    their curvature stencils (the grid's bending samples; -1 rows for the others)."""
    c11, g = _membrane(p)
    springs, alt, stencil = _rectangle_terms(x, cells, c11, g, p["bending_stiffness"])
    if len(rest):
        s2, a2 = _triangle_terms(x, rest, p["stretch_stiffness"], p["bending_stiffness"])
        springs, alt, stencil = springs + s2, alt + a2, stencil + [(-1, -1, -1)] * len(a2)
    merged = {}
    for i, j, k in springs:
        key = (min(i, j), max(i, j))
        merged[key] = merged.get(key, 0.0) + k
    return merged, alt, stencil


def build_cloth(top: Topology, name: str = "cloth", density: float | None = 0.15, mass: float | None = None,
                **params) -> Body:
    """Cloth body from the triangles of ``top``; ``density`` areal [kg/m^2] or total
    ``mass``; ``params``: see DEFAULTS and the module docstring."""
    p = merge("cloth", DEFAULTS, params)
    if len(top.triangles) == 0:
        raise MeshError(top.source or "<generated>", "a cloth object needs triangle (or quad) cells")
    x = top.points
    cells, rest = _cells(x, top.triangles)
    masses = _masses(x, cells, rest, None if mass is not None else density, mass)
    unused = masses == 0
    if unused.any():
        masses[unused] = masses[~unused].mean()
    merged, alt, stencil = _network(x, cells, rest, p)
    pairs = np.array(list(merged), dtype=np.int64).reshape(-1, 2)
    ks = np.array(list(merged.values()))
    beta = p["damping"]
    springs = {"stretch": tag(Springs.from_positions(x, pairs, ks, beta * ks),
                              cloth_roles(pairs, cells, rest))}  # sides stretch, diagonals shear
    altitude, bend_stencil = None, None
    if alt:
        a = np.array(alt)
        idx, kb = a[:, :4].astype(np.int64), a[:, 4]
        altitude = AltitudeSprings.from_positions(x, idx, EDGE_EDGE, kb, beta * kb, drop_degenerate=False)
        keep = np.isfinite(altitude.altitudes(x))  # what from_positions drops, with the stencils kept in step
        altitude = AltitudeSprings(idx[keep], EDGE_EDGE, altitude.rest[keep], kb[keep], beta * kb[keep])
        bend_stencil = np.array(stencil, dtype=np.int64).reshape(-1, 3)[keep]
    nailed = np.flatnonzero(unused)
    notes = list(top.notes) + ([f"{int(unused.sum())} points on no triangle are nailed in place"] if unused.any() else [])
    rho = float(masses[~unused].sum() / triangle_areas(x, top.triangles).sum())
    body = Body(name, "cloth", x.copy(), masses, len(x), springs, altitude, nailed, {"triangle": top.triangles.copy()},
                notes=notes, bend_stencil=bend_stencil)
    if p["air_drag"] > 0:
        body.air_drag = np.where(unused, 0.0, p["air_drag"] * masses / rho)
        body.air_normal = True
    return body
