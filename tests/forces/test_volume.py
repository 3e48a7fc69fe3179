"""Volume springs: the force is the energy's gradient, internal (no net force or torque),
and a uniform strain stores the bulk energy k/2 tr(eps)^2 per unit volume."""

import numpy as np
import pytest

from hairsim.forces import VolumeSprings
from tests.forces.test_forces import fd_force, force_of

RNG = np.random.default_rng(5)
TETS = np.array([[0, 1, 2, 3], [1, 2, 3, 4], [0, 2, 3, 5]])


def _deformed():
    rest = RNG.normal(size=(6, 3))
    body = VolumeSprings.from_positions(rest, TETS, RNG.uniform(1, 5, 3), RNG.uniform(0.1, 1, 3))
    return rest, body, rest + 0.2 * RNG.normal(size=rest.shape)


def test_rest_volumes_are_positive_whatever_the_corner_order():
    x = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    for tet in ([0, 1, 2, 3], [0, 2, 1, 3]):
        body = VolumeSprings.from_positions(x, [tet], 1.0, 0.0)
        assert body.rest[0] == pytest.approx(1 / 6)
        assert body.volumes(x)[0] == pytest.approx(1 / 6)


def test_force_is_minus_the_energy_gradient_far_from_rest():
    _, body, x = _deformed()
    np.testing.assert_allclose(force_of(body, x), fd_force(body.energy, x), rtol=1e-6, atol=1e-8)


def test_forces_have_no_net_force_or_torque_with_damping():
    _, body, x = _deformed()
    v = RNG.normal(size=x.shape)
    f = np.zeros_like(x)
    body.accumulate(x, v, 0.0, f)
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * np.abs(f).max()
    assert np.abs(np.cross(x, f).sum(axis=0)).max() < 1e-12 * np.abs(np.cross(x, f)).max()


def test_a_uniform_strain_stores_the_bulk_energy():
    """Any tetrahedra under x -> (I + eps) x store k/2 tr(eps)^2 V0 to first order, and a
    rotation or a volume-preserving shear stores nothing."""
    rest, body, _ = _deformed()
    V0 = body.rest
    k = body.k
    eps = 1e-4 * np.array([[1.0, 0.3, 0], [0.3, -0.5, 0.2], [0, 0.2, 2.0]])
    e = body.energy(rest @ (np.eye(3) + eps).T)
    assert e == pytest.approx(0.5 * np.trace(eps) ** 2 * (k * V0).sum(), rel=1e-3)
    c, s = np.cos(0.7), np.sin(0.7)
    turn = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    shear = np.array([[1, 0.3, 0], [0, 1, 0], [0, 0, 1]])
    assert body.energy(rest @ turn.T) < 1e-20
    assert body.energy(rest @ shear.T) < 1e-20
