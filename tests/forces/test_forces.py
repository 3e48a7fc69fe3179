"""Forces against central finite differences of their energies; internal forces sum to zero."""

import numpy as np
import pytest

from hairsim.forces import Attractor, Drag, Gravity, Springs, Vortex, Wind
from hairsim.mesh.generators import grid_points, grid_springs

RNG = np.random.default_rng(7)


def fd_force(energy, x, eps=1e-6):
    """-grad E by central differences."""
    g = np.zeros_like(x)
    for i in range(x.shape[0]):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, c] += eps
            xm[i, c] -= eps
            g[i, c] = -(energy(xp) - energy(xm)) / (2 * eps)
    return g


def force_of(force, x, v=None, t=0.0):
    f = np.zeros_like(x)
    force.accumulate(x, np.zeros_like(x) if v is None else v, t, f)
    return f


def random_springs(n=12, m=30, kd=0.0):
    x = RNG.normal(size=(n, 3))
    idx = np.array([RNG.choice(n, 2, replace=False) for _ in range(m)])
    rest = RNG.uniform(0.2, 2.0, m)
    return x, Springs(idx, rest, RNG.uniform(1, 100, m), kd)


def test_springs_match_energy_gradient():
    for _ in range(5):
        x, springs = random_springs()
        np.testing.assert_allclose(force_of(springs, x), fd_force(springs.energy, x), rtol=1e-6, atol=1e-6)


def test_springs_internal_forces_sum_to_zero_with_damping():
    x, springs = random_springs(kd=3.0)
    v = RNG.normal(size=x.shape)
    f = force_of(springs, x, v)
    assert np.abs(f.sum(axis=0)).max() < 1e-11 * np.abs(f).max()
    torque = np.cross(x, f).sum(axis=0)  # central forces: no net torque either
    assert np.abs(torque).max() < 1e-10 * np.abs(f).max()


def test_damping_opposes_relative_velocity_along_spring():
    springs = Springs(np.array([[0, 1]]), [1.0], [0.0], [2.0])
    x = np.array([[0.0, 0, 0], [1.0, 0, 0]])
    v = np.array([[0.0, 0, 0], [3.0, 5.0, 0]])  # separating at 3 m/s, sliding sideways at 5
    f = force_of(springs, x, v)
    assert f[1].tolist() == pytest.approx([-6.0, 0.0, 0.0])  # -kd * 3 along the spring only
    assert f[0].tolist() == pytest.approx([6.0, 0.0, 0.0])


def test_rest_length_defaults_to_initial_distance():
    x = RNG.normal(size=(5, 3))
    idx = np.array([[0, 1], [1, 2], [3, 4]])
    s = Springs.from_positions(x, idx, 10.0, 0.1)
    assert np.allclose(force_of(s, x), 0.0)
    np.testing.assert_allclose(s.rest, np.linalg.norm(x[idx[:, 0]] - x[idx[:, 1]], axis=1))


def test_gather_and_scatter_kernels_agree():
    n = 120
    x = grid_points(n, n, 1.0, 1.0) + RNG.normal(scale=1e-3, size=(n * n, 3))
    v = RNG.normal(size=x.shape)
    idx = np.concatenate(list(grid_springs(n, n).values()))
    gather = Springs(idx, 0.01, 500.0, 0.5)
    assert gather.ptr.shape[0] == n * n + 1  # large: gather selected
    scatter = Springs(idx[:100], 0.01, 500.0, 0.5)
    assert scatter.ptr.shape[0] == 0
    from hairsim.forces.springs import _spring_forces_scatter
    f_scatter = np.zeros_like(x)
    _spring_forces_scatter(x, v, gather.first, gather.second, gather.rest, gather.ks, gather.kd, f_scatter)
    np.testing.assert_allclose(force_of(gather, x, v), f_scatter, rtol=1e-12, atol=1e-9)


def test_gravity_matches_energy_gradient():
    mass = RNG.uniform(0.1, 2, 6)
    grav = Gravity(np.array([0.3, -1.0, -9.81]), mass)
    x = RNG.normal(size=(6, 3))
    np.testing.assert_allclose(force_of(grav, x), fd_force(grav.energy, x), rtol=1e-7)
    np.testing.assert_allclose(force_of(grav, x), mass[:, None] * grav.g)


def test_drag_is_minus_k_v_per_particle():
    k = np.array([0.0, 1.0, 2.5])
    v = RNG.normal(size=(3, 3))
    np.testing.assert_array_equal(force_of(Drag(k), np.zeros((3, 3)), v), -k[:, None] * v)
    assert Drag(k).energy(np.zeros((3, 3))) == 0.0


@pytest.mark.parametrize("falloff", [0.0, 1.0, 2.0, 3.5])
def test_attractor_force_matches_energy_gradient(falloff):
    field = Attractor(center=(0.1, -0.2, 0.3), strength=2.0, falloff=falloff, eps=0.3)
    x = RNG.normal(size=(8, 3))
    np.testing.assert_allclose(force_of(field, x), fd_force(field.energy, x), rtol=1e-6, atol=1e-8)
    # it attracts: the force points toward the centre
    assert np.all(np.einsum("ij,ij->i", force_of(field, x), x - np.array(field.center)) < 0)


def test_inverse_square_attractor_far_field():
    field = Attractor(center=(0, 0, 0), strength=3.0, falloff=2.0, eps=1e-3)
    f = force_of(field, np.array([[10.0, 0, 0]]))
    assert f[0, 0] == pytest.approx(-3.0 / 100.0, rel=1e-6)


def test_wind_force_and_gusts():
    t = 0.3
    wind = Wind(direction=(0, 3, 4), speed=2.0, gust_amplitude=0.5, gust_frequency=1.5, phase=0.2, mode="force")
    x = RNG.normal(size=(4, 3))
    expected = np.array([0, 0.6, 0.8]) * (2.0 + 0.5 * np.sin(2 * np.pi * 1.5 * t + 0.2))
    np.testing.assert_allclose(force_of(wind, x, t=t), np.tile(expected, (4, 1)), rtol=1e-14)
    np.testing.assert_allclose(force_of(wind, x, t=t), fd_force(lambda y: wind.energy(y, t), x), rtol=1e-6)


def test_wind_drag_mode_is_relative_velocity_drag():
    wind = Wind(direction=(1, 0, 0), speed=5.0, mode="drag", coupling=0.2)
    v = np.array([[5.0, 0, 0], [0.0, 1.0, 0]])
    f = force_of(wind, np.zeros((2, 3)), v)
    np.testing.assert_allclose(f, [[0, 0, 0], [1.0, -0.2, 0]])  # c (w - v)
    assert not wind.conservative


def test_vortex_swirls_about_axis():
    vortex = Vortex(center=(1, 1, 0), axis=(0, 0, 2), strength=1.0, core=0.5, mode="force")
    x = np.array([[2.0, 1.0, 7.0], [1.0, 1.0 + 0.5, -3.0]])
    f = force_of(vortex, x)
    # tangential, in the plane normal to the axis, counter-clockwise about +z
    np.testing.assert_allclose(f[0], [0, 1.0 / (1 + 0.25), 0])
    np.testing.assert_allclose(f[1], [-0.5 / (0.25 + 0.25), 0, 0])
    r = x - np.array([1.0, 1.0, 0.0])
    r[:, 2] = 0
    assert np.allclose(np.einsum("ij,ij->i", f, r), 0)


def test_bad_field_parameters_are_rejected():
    with pytest.raises(ValueError, match="mode"):
        Wind(mode="suction")
    with pytest.raises(ValueError, match="direction"):
        Wind(direction=(0, 0, 0))
    with pytest.raises(ValueError, match="core"):
        Vortex(core=0.0)
