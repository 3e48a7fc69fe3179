"""Self-collision (hairsim.selfcollide): its geometry against independent references, its
impulses against momentum conservation, and the guarantee that a motion free of
intersections stays free of them."""

from __future__ import annotations

import numpy as np
import pytest

from hairsim import selfcollide as S
from hairsim.selfcollide import filter as F

from .geometry import edge_triangle_intersections

RNG = np.random.default_rng(7)


def _t(a):
    return tuple(float(c) for c in a)


def test_coplanar_times_are_the_real_roots_of_the_triple_product():
    """The times four moving points are coplanar: every real root of the cubic in [0, 1],
    from numpy's companion-matrix roots of the product sampled at four times."""
    found = 0
    for _ in range(300):
        e1, d1, e2, d2, e3, d3 = RNG.normal(size=(6, 3))
        f = lambda t: np.dot(np.cross(e1 + t * d1, e2 + t * d2), e3 + t * d3)  # noqa: E731
        ts = np.array([0.0, 1 / 3, 2 / 3, 1.0])
        coeffs = np.linalg.solve(np.vander(ts, 4), [f(t) for t in ts])
        expect = sorted(r.real for r in np.roots(coeffs) if abs(r.imag) < 1e-9 and 0.0 <= r.real <= 1.0)
        out = np.empty(8)
        k = S.coplanar_times(_t(e1), _t(d1), _t(e2), _t(d2), _t(e3), _t(d3), out)
        got = list(out[:k])
        assert len(got) == len(expect), (got, expect)
        assert np.allclose(got, expect, atol=1e-9)
        found += len(got)
    assert found > 50  # the sample does exercise roots


def test_closest_points_are_no_farther_than_any_sampled_point():
    for _ in range(200):
        p, a, b, c = RNG.normal(size=(4, 3))
        wa, wb, wc = S.closest_on_triangle(_t(p), _t(a), _t(b), _t(c))
        assert min(wa, wb, wc) >= -1e-12 and abs(wa + wb + wc - 1.0) < 1e-12
        best = np.linalg.norm(p - (wa * a + wb * b + wc * c))
        s, t = np.meshgrid(np.linspace(0, 1, 60), np.linspace(0, 1, 60))
        inside = s + t <= 1
        q = a + s[inside][:, None] * (b - a) + t[inside][:, None] * (c - a)
        sampled = np.linalg.norm(q - p, axis=1).min()
        assert best <= sampled + 1e-12 and sampled - best < 0.05
        p1, q1, p2, q2 = RNG.normal(size=(4, 3))
        s, t = S.closest_on_segments(_t(p1), _t(q1), _t(p2), _t(q2))
        best = np.linalg.norm(p1 + s * (q1 - p1) - p2 - t * (q2 - p2))
        g = np.linspace(0, 1, 400)
        sampled = np.linalg.norm((p1 + g[:, None, None] * (q1 - p1)) - (p2 + g[None, :, None] * (q2 - p2)),
                                 axis=2).min()
        assert best <= sampled + 1e-12 and sampled - best < 0.02


def _two_sheets(speed, h, nailed_lower=False):
    """A square of two triangles at z = 0 and a triangle 5 cm above it falling at ``speed``."""
    lower = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    upper = np.array([[-0.2, -0.1, 0.05], [0.3, -0.2, 0.05], [0.0, 0.3, 0.06]])
    x0 = np.vstack([lower, upper])
    tris = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6]])
    pk = S.pack([(tris[:2], np.zeros((0, 2)), 0.01, 0.3), (tris[2:], np.zeros((0, 2)), 0.01, 0.3)], x0)
    inv_mass = np.ones(7)
    if nailed_lower:
        inv_mass[:4] = 0.0
    v = np.zeros((7, 3))
    v[4:, 2], v[4:, 0] = -speed, 0.3 * speed
    return pk, x0, x0 + h * v, v, inv_mass, tris


@pytest.mark.parametrize("nailed", [False, True])
def test_a_fast_triangle_stops_at_the_thickness_and_momentum_is_kept(nailed):
    """A triangle that would pass 1 m through a sheet in one substep ends above it, no
    closer than the thickness less a rounding margin; with a free sheet the impulses
    conserve momentum to rounding."""
    h = 0.01
    pk, x0, x, v, inv_mass, tris = _two_sheets(100.0, h, nailed)
    p0 = (v / np.where(inv_mass > 0, inv_mass, np.inf)[:, None]).sum(axis=0)
    stats = np.zeros(3)
    S.resolve(pk, S.no_lists(), x0, x, v, inv_mass, h, stats)
    assert edge_triangle_intersections(x, tris) == 0
    # the upper triangle's vertices lie above the lower sheet's triangles
    for i in range(4, 7):
        d = min(S.point_triangle_distance(_t(x[i]), _t(x[a]), _t(x[b]), _t(x[c])) for a, b, c in tris[:2])
        assert d >= 0.01 * 0.99
    if not nailed:
        p1 = (v / inv_mass[:, None]).sum(axis=0)
        assert np.allclose(p1, p0, rtol=0, atol=1e-12 * np.abs(p0).max())
    else:
        assert np.array_equal(x[:4], x0[:4])  # nailed particles never move
    assert np.allclose(v[:4] if nailed else 0.0, 0.0)


def test_the_result_does_not_depend_on_when_the_candidate_list_was_built():
    h = 0.01
    pk, x0, x, v, inv_mass, _ = _two_sheets(3.0, h)
    fresh_x, fresh_v = x.copy(), v.copy()
    S.resolve(pk, S.no_lists(), x0, fresh_x, fresh_v, inv_mass, h, np.zeros(3))
    # a list built for a wider, earlier motion (still valid for this one)
    xlo, xhi = np.minimum(x0, x) - 0.001, np.maximum(x0, x) + 0.001
    stale = S.candidates(pk, xlo, xhi) + (xlo, xhi)
    assert len(stale[0]) >= 1
    old_x, old_v = x.copy(), v.copy()
    S.resolve(pk, stale, x0, old_x, old_v, inv_mass, h, np.zeros(3))
    assert np.array_equal(fresh_x, old_x) and np.array_equal(fresh_v, old_v)


def test_impact_zones_end_every_collision_and_keep_momentum():
    """The fail-safe alone (stage 3, without the impulses of stages 1 and 2): a triangle
    driven through a sheet is merged with it into a zone that moves as one."""
    h = 0.01
    pk, x0, x, v, inv_mass, tris = _two_sheets(100.0, h)
    u = (x - x0) / h
    lists = S.candidates(pk, np.minimum(x0, x), np.maximum(x0, x)) + (np.minimum(x0, x), np.maximum(x0, x))
    hits, count = F._collisions(pk, lists[0], lists[1], x0, u, v, inv_mass, h, False, np.empty((4, 4), np.int64))
    assert count > 0
    p0 = u.sum(axis=0)
    lists, passes = F._zones(pk, lists, x0, u, v, inv_mass, h, hits, count)
    assert passes <= S.ZONE_PASSES
    assert F._collisions(pk, lists[0], lists[1], x0, u, v, inv_mass, h, False, hits)[1] == 0
    assert np.allclose(u.sum(axis=0), p0, atol=1e-12)
    for s in np.linspace(0.0, 1.0, 11):  # no intersection anywhere along the motion
        assert edge_triangle_intersections(x0 + s * h * u, tris) == 0


def test_mesh_neighbours_never_collide():
    """A flat sheet whose spacing is under the thickness: pairs that are close at rest
    are neighbours, so the filter leaves its in-plane motion alone."""
    n = 6
    g = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 2) * 0.002
    x0 = np.column_stack([g, np.zeros(len(g))])
    idx = np.arange(n * n).reshape(n, n)
    tris = np.concatenate([np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()], 1),
                           np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()], 1)])
    pk = S.pack([(tris, np.zeros((0, 2)), 0.005, 0.3)], x0)
    v = RNG.normal(size=x0.shape) * 0.01
    v[:, 2] = 0.0
    h = 1e-3
    x = x0 + h * v
    x1, v1 = x.copy(), v.copy()
    S.resolve(pk, S.no_lists(), x0, x1, v1, np.ones(len(x0)), h, np.zeros(3))
    assert np.array_equal(v1, v) and np.allclose(x1, x, rtol=0, atol=1e-15)


# a substep measured on a cloth collapsing onto the floor (implicit Euler, h = 1/240): the
# lower triangle tilts while a vertex of the upper one passes through it near t = 0.96
TILT_X0 = [[0.47158577557357506, 0.01779689436907814, -0.002801495184853812],
           [0.49678235801115517, 0.01388426616382932, -0.001481349764636027],
           [0.4996010736363305, 0.0406819666821033, -0.0018097902428501982],
           [0.47157130082089765, 0.018995015244833983, 0.002323092352215648],
           [0.4971471244268611, 0.016614003148738316, -0.0006150622128183582],
           [0.4995153499477157, 0.04046766569381639, 0.004905132323242401]]
TILT_X1 = [[0.4690417377676867, 0.03142535377017222, -0.0034425724542780536],
           [0.4940149700593006, 0.025799952578176577, -0.0007591977985215063],
           [0.49873111719679597, 0.05284771363695768, -0.0016143113206186662],
           [0.46908086765836826, 0.03247406625416101, 0.0029183548209491283],
           [0.4945118178800465, 0.029041354201400013, -0.0009006257165138086],
           [0.49874708284058944, 0.05261953312910414, 0.004758425542522882]]


def test_a_vertex_passing_a_tilting_triangle_is_stopped():
    """The contact normal is oriented by the side the vertex started on along the start
    normal (not along the tilted normal at contact, which points the other way here)."""
    x0, x = np.array(TILT_X0), np.array(TILT_X1)
    tris = np.array([[0, 1, 2], [3, 4, 5]])
    h = 1 / 240
    assert edge_triangle_intersections(x, tris) > 0  # the motion as given crosses
    pk = S.pack([(tris[:1], np.zeros((0, 2)), 0.005, 0.3), (tris[1:], np.zeros((0, 2)), 0.005, 0.3)], x0)
    v = (x - x0) / h
    lists = S.candidates(pk, np.minimum(x0, x), np.maximum(x0, x))
    assert F._collisions(pk, *lists, x0, v, v.copy(), np.ones(6), h, False, np.empty((4, 4), np.int64))[1] > 0
    S.resolve(pk, S.no_lists(), x0, x, v, np.ones(6), h, np.zeros(3))
    for s in np.linspace(0.0, 1.0, 41):
        assert edge_triangle_intersections(x0 + s * (x - x0), tris) == 0
