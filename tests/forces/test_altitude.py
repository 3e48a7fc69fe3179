"""Altitude springs: exact energy gradient, conservation, geometry, recovery."""

import numpy as np
import pytest

from hairsim.forces.altitude import EDGE_EDGE, POINT_FACE, AltitudeSprings, tetrahedron_terms
from tests.forces.test_forces import fd_force, force_of

RNG = np.random.default_rng(11)
REGULAR = np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) * 0.1


def springs_for(x, rest_scale=0.7, kd=0.0):
    idx, kind = tetrahedron_terms([[0, 1, 2, 3]])
    s = AltitudeSprings.from_positions(x, idx, kind, 300.0, kd)
    return AltitudeSprings(s.idx, s.kind, s.rest * rest_scale, s.ks, s.kd)


@pytest.mark.parametrize("trial", range(6))
def test_force_is_the_exact_gradient_of_the_energy(trial):
    x = REGULAR + RNG.normal(scale=0.03, size=(4, 3))
    s = springs_for(REGULAR, rest_scale=1.3)
    np.testing.assert_allclose(force_of(s, x), fd_force(s.energy, x, eps=1e-7), rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("flatness", [1e-2, 1e-4])
def test_gradient_holds_near_degenerate_tetrahedra(flatness):
    x = REGULAR.copy()
    x[:, 2] *= flatness  # nearly flat: altitudes ~ flatness, still above the cut-off
    s = springs_for(REGULAR)
    f = force_of(s, x)
    eps = 1e-3 * 0.1 * flatness  # a thousandth of the flattened height: truncation and round-off both small
    np.testing.assert_allclose(f, fd_force(s.energy, x, eps=eps), rtol=1e-5,
                               atol=1e-6 * np.abs(f).max())
    assert np.abs(f).max() > 1.0  # a strongly flattened tet is pushed back out


def test_internal_forces_conserve_momentum_and_angular_momentum():
    x = REGULAR + RNG.normal(scale=0.03, size=(4, 3))
    v = RNG.normal(size=(4, 3))
    s = springs_for(REGULAR, kd=2.0)
    f = force_of(s, x, v)
    scale = np.abs(f).max()
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * scale
    assert np.abs(np.cross(x, f).sum(axis=0)).max() < 1e-12 * scale


def test_altitudes_have_the_right_lengths():
    # unit right-angle corner: point-face altitude of the apex is 1; opposite edges of
    # a regular tetrahedron of edge a are a/sqrt(2) apart
    x = np.array([[0.0, 0, 1], [0, 0, 0], [1, 0, 0], [0, 1, 0]])
    s = AltitudeSprings.from_positions(x, [[0, 1, 2, 3]], [POINT_FACE], 1.0, 0.0)
    assert s.rest[0] == pytest.approx(1.0)
    a = np.linalg.norm(REGULAR[0] - REGULAR[1])
    e = AltitudeSprings.from_positions(REGULAR, [[0, 1, 2, 3]], [EDGE_EDGE], 1.0, 0.0)
    assert abs(e.rest[0]) == pytest.approx(a / np.sqrt(2))


def test_degenerate_terms_are_dropped_and_exert_nothing():
    line = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    idx, kind = tetrahedron_terms([[0, 1, 2, 3]])
    assert AltitudeSprings.from_positions(line, idx, kind, 1.0, 0.0).m == 0
    kept = AltitudeSprings(idx, kind, 0.1, 1.0, 0.0)
    assert np.all(force_of(kept, line) == 0.0)


def test_inverted_tetrahedron_is_pushed_back_through():
    s = springs_for(REGULAR, rest_scale=1.0)
    inverted = REGULAR.copy()
    inverted[0] = -inverted[0]  # reflect the apex: every point-face altitude of 0 changes sign
    f = force_of(s, inverted)
    # the apex is pushed back toward its original side
    assert np.dot(f[0], REGULAR[0] - inverted[0]) > 0


def test_parallel_two_pass_kernels_match_the_serial_scatter():
    from hairsim.forces.altitude import _altitude_forces

    rng = np.random.default_rng(3)
    n_tets = 400  # 2,800 terms: above PARALLEL_MIN_ITEMS
    base = rng.normal(size=(n_tets * 4, 3))
    tets = np.arange(n_tets * 4).reshape(-1, 4)
    idx, kind = tetrahedron_terms(tets)
    s = AltitudeSprings.from_positions(base, idx, kind, 50.0, 0.3)
    assert s.ptr.shape[0] > 1  # the two-pass kernels are selected
    x = base + rng.normal(scale=0.05, size=base.shape)
    v = rng.normal(size=base.shape)
    serial = np.zeros_like(x)
    _altitude_forces(x, v, s.idx, s.kind, s.rest, s.ks, s.kd, serial)
    np.testing.assert_allclose(force_of(s, x, v), serial, rtol=1e-12, atol=1e-12 * np.abs(serial).max())
