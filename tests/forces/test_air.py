"""Air drag acts per unit length or area, so terminal speeds do not depend on the mesh
(issue 14); mass-proportional drag reaches g / drag."""

from __future__ import annotations

import numpy as np
import pytest

from hairsim.forces import AirDrag, Wind
from hairsim.mesh import build_cloth
from hairsim.mesh import generators as gen
from hairsim.scene.assemble import assemble
from hairsim.state import State
from hairsim.system import System
from hairsim.forces import Drag, Gravity

G = 9.81


def _fall(system, seconds, dt):
    for _ in range(int(round(seconds * 30))):
        system.advance(1 / 30, dt, "implicit_euler")
    return system.state.v[: system.state.n]


@pytest.mark.parametrize("nx", [8, 32])
def test_a_falling_sheet_reaches_rho_g_over_c_at_any_resolution(nx):
    rho, c = 0.15, 0.5
    body = build_cloth(gen.cloth_grid(nx + 1, nx + 1, 0.5, 0.5), density=rho, air_drag=c)
    system = assemble([body]).system
    v = _fall(system, 3.0, 1 / 300)  # time constant rho / c = 0.3 s: 10 of them
    np.testing.assert_allclose(v[:, 2], -rho * G / c, rtol=0.03)


def test_mass_proportional_drag_reaches_g_over_drag():
    for mass in (1e-3, 1.0):
        state = State(np.zeros((1, 3)), mass=np.array([mass]))
        system = System(state, [Gravity(np.array([0.0, 0.0, -G])), Drag(2.0)])
        v = _fall(system, 4.0, 1 / 300)
        assert v[0, 2] == pytest.approx(-G / 2.0, rel=0.03)


def test_an_edge_on_sheet_feels_no_air_and_wind_pushes_through_air_drag():
    body = build_cloth(gen.cloth_grid(5, 5, 0.2, 0.2), density=0.1, air_drag=1.0)
    x = body.x
    n = len(x)
    c = body.air_drag
    force = AirDrag(np.arange(n), c, True, body.cells["triangle"], np.zeros((0, 16)))
    f = np.zeros((n, 3))
    force.accumulate(x, np.tile([1.0, 0.0, 0.0], (n, 1)), 0.0, f)  # sliding in its own plane
    assert np.abs(f).max() == 0.0
    wind = Wind(direction=(0, 0, 1), speed=3.0)
    blown = AirDrag(np.arange(n), c, True, body.cells["triangle"], wind.params.reshape(1, -1))
    f[:] = 0.0
    blown.accumulate(x, np.zeros((n, 3)), 0.0, f)  # at rest in a 3 m/s updraught
    assert f[:, 2].sum() == pytest.approx(1.0 * 0.2 * 0.2 * 3.0, rel=1e-12)  # c A u


def test_air_damping_blocks_match_finite_differences_in_v():
    rng = np.random.default_rng(3)
    body = build_cloth(gen.cloth_grid(4, 4, 0.2, 0.2), density=0.1, air_drag=1.0)
    x = body.x + 0.01 * rng.normal(size=body.x.shape)
    n = len(x)
    line = rng.uniform(0.1, 1.0, n)
    normal = np.arange(n) % 2 == 0
    force = AirDrag(np.arange(n), line, normal, body.cells["triangle"], Wind(speed=2.0).params.reshape(1, -1))
    v = rng.normal(size=(n, 3))
    from hairsim.linalg.blocks import dense

    c = dense(force.jacobian(x, v), n, hk=0.0, hd=1.0)
    eps = 1e-6
    fd = np.zeros((3 * n, 3 * n))
    for k in range(3 * n):
        dv = np.zeros(3 * n)
        dv[k] = eps
        fp, fm = np.zeros((n, 3)), np.zeros((n, 3))
        force.accumulate(x, v + dv.reshape(n, 3), 0.0, fp)
        force.accumulate(x, v - dv.reshape(n, 3), 0.0, fm)
        fd[:, k] = -(fp - fm).reshape(-1) / (2 * eps)
    np.testing.assert_allclose(c, fd, atol=1e-8)
