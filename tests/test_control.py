"""Nail, scripted particles, Drag, Create and Attach, and the event timeline."""

import numpy as np
import pytest

from hairsim.scene.assemble import assemble
from hairsim.control import Circle, Keyframes, Rigid
from hairsim.forces import Gravity, Springs
from hairsim.integrators import INTEGRATORS
from hairsim.mesh import build_hair, validate
from hairsim.mesh.generators import helix_strands
from hairsim.state import State
from hairsim.system import System
from hairsim.stability import estimate_dt

G = np.array([0.0, 0.0, -9.81])


def chain(n=5, ks=200.0, kd=0.1, m=0.05):
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(0, 0.4, n)
    state = State(x, mass=m)
    idx = np.stack([np.arange(n - 1), np.arange(1, n)], 1)
    return System(state, [Gravity(G), Springs.from_positions(x, idx, ks, kd)])


@pytest.mark.parametrize("name", INTEGRATORS)
def test_nailed_particle_is_bit_identical_over_1000_steps(name):
    system = chain()
    system.nail(2)
    x2 = system.state.x[2].copy()
    system.advance(1000 * 1e-4, 1e-4, name)
    assert system.state.x[2].tobytes() == x2.tobytes()
    assert np.abs(system.state.x[-1] - [0.4, 0, 0]).max() > 1e-3  # the rest moved


@pytest.mark.parametrize("name", ["symplectic_euler", "rk4", "implicit_euler"])
def test_keyframed_particle_follows_its_path_exactly(name):
    system = chain()
    path = Keyframes([0], [0.0, 0.5, 1.0], [[[0, 0, 0]], [[0.2, 0, 0.1]], [[0.2, 0.3, 0.1]]])
    system.script(path)
    for frame in range(30):
        system.advance(1 / 30, 1e-4, name)
        t = system.t
        expect = np.interp(t, [0, 0.5, 1.0], [0, 0.2, 0.2]), np.interp(t, [0, 0.5, 1], [0, 0, 0.3]), \
            np.interp(t, [0, 0.5, 1], [0, 0.1, 0.1])
        np.testing.assert_allclose(system.state.x[0], expect, atol=1e-12)
    # velocity is the path's derivative on the second segment: (0, 0.3, 0) / 0.5 s
    np.testing.assert_allclose(system.state.v[0], [0, 0.6, 0], atol=1e-12)


def test_rigid_roots_move_the_strand_which_follows_with_bounded_lag():
    top = validate(helix_strands([[0, 0, 0]], direction=(0, 0, -1), length=0.2, segments=12, radius=0.01))
    body = build_hair(top, stretch_stiffness=20.0, bending_stiffness=1e-7, twist_stiffness=1e-7, damping=5e-6)
    asm = assemble([body], drag=2e-4)
    system = asm.system
    roots = np.flatnonzero(system.state.inv_mass == 0)
    track = Rigid(roots, [0.0, 1.0], [[0, 0, 0], [0.3, 0, 0]], [0.0, np.pi / 2], axis=(0, 0, 1), pivot=(0, 0, 0))
    system.script(track)
    x0 = system.state.x[roots].copy()
    dt = estimate_dt(system, "symplectic_euler")
    lag = []
    for frame in range(45):
        system.advance(1 / 30, dt, "symplectic_euler")
        t = min(system.t, 1.0)
        ang = np.pi / 2 * t
        rot = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
        np.testing.assert_allclose(system.state.x[roots], x0 @ rot.T + [0.3 * t, 0, 0], atol=1e-12)
        tip = system.state.x[body.strands[0][-1]]
        lag.append(abs(tip[0] - system.state.x[roots[0], 0]))
    assert max(lag) < 0.2  # the tip trails its root by less than the strand's length
    assert lag[-1] < 0.05  # and catches up once the head stops
    assert np.all(np.isfinite(system.state.x))


def test_circle_track_moves_at_constant_angular_velocity():
    system = chain()
    system.script(Circle([4], center=(0, 0, 0), axis=(0, 0, 1), angular_velocity=2.0))
    system.advance(0.5, 1e-4, "rk4")
    np.testing.assert_allclose(system.state.x[4], [0.4 * np.cos(1.0), 0.4 * np.sin(1.0), 0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(system.state.v[4]), 0.8, rtol=1e-12)


def test_drag_settles_at_target_minus_gravity_offset():
    m, ks = 0.2, 50.0
    state = State([[0.0, 0, 0]], mass=m)
    system = System(state, [Gravity(G)])
    system.drag(0, target=(0.3, 0.1, 0.5), ks=ks, kd=2.0)  # decays at zeta w = 5 /s
    for _ in range(180):  # 6 s: e^-30 of the initial offset is left
        system.advance(1 / 30, 1e-3, "rk4")
    np.testing.assert_allclose(system.state.x[0], [0.3, 0.1, 0.5 - m * 9.81 / ks], atol=1e-9)
    system.release(0)
    system.advance(0.1, 1e-3, "rk4")
    assert system.state.v[0, 2] < -0.5  # released: falls


def test_create_and_attach_mid_run_oscillate_at_sqrt_ks_over_m_without_recompiling():
    from hairsim.integrators.protocol import run_frame

    state = State([[0.0, 0, 0]], mass=1.0)
    state.nail(0)
    system = System(state, [])
    system.advance(0.1, 1e-4, "symplectic_euler")
    signatures = len(run_frame.signatures)
    ks, m, A = 40.0, 0.25, 0.05
    for k in range(5):  # grow past the initial capacity; each stretched by A along its spring
        direction = np.array([np.cos(0.5 * k), np.sin(0.5 * k), 0.0])
        i = system.create((1.0 + A) * direction, mass=m)
        system.attach(0, i, ks=ks, kd=0.0, rest=1.0)
    t0 = system.t
    w = np.sqrt(ks / m)
    for _ in range(20):
        system.advance(0.05, 1e-5, "symplectic_euler")
        stretch = np.linalg.norm(system.state.x[1:], axis=1) - 1.0
        np.testing.assert_allclose(stretch, A * np.cos(w * (system.t - t0)), atol=2e-4)
    assert len(run_frame.signatures) == signatures  # no new compilation


def test_event_timeline_applies_every_action_deterministically():
    def run():
        system = chain()
        system.schedule(0.1, "nail", i=0)
        system.schedule(0.2, "create", position=(0.5, 0, 0), mass=0.05)
        system.schedule(0.2, "attach", i=4, j=5, ks=100.0, kd=0.1)
        system.schedule(0.3, "drag", i=5, path=([0.3, 0.6], [(0.5, 0, 0), (0.6, 0, 0.2)]), ks=50.0, kd=0.5)
        system.schedule(0.6, "release", i=5)
        system.schedule(0.7, "unnail", i=0)
        snapshots = []
        for _ in range(24):
            system.advance(1 / 30, 1e-4, "symplectic_euler")
            snapshots.append(system.state.x.copy())
        return system, snapshots

    a, sa = run()
    b, sb = run()
    assert a.state.n == 6 and a.model.n_attached == 1
    assert all(x.tobytes() == y.tobytes() for x, y in zip(sa, sb))
    # nailed from the first substep at or after 0.1 s until 0.7 s
    frames_nailed = [k for k in range(24) if 0.1 + 1 / 30 <= (k + 1) / 30 <= 0.7]
    for k in frames_nailed[1:]:
        assert sa[k][0].tobytes() == sa[frames_nailed[0]][0].tobytes()
    assert np.abs(sa[-1][0] - sa[frames_nailed[-1]][0]).max() > 0  # unnailed: moves again


def test_event_at_a_substep_boundary_is_applied_there():
    state = State([[0.0, 0, 0]], mass=1.0)
    system = System(state, [Gravity(G)])
    system.schedule(0.0105, "nail", i=0)  # first boundary at or after: 0.011 with h = 1e-3
    system.advance(0.02, 1e-3, "symplectic_euler")
    # symplectic Euler after k steps of h: z = -g h^2 k (k + 1) / 2
    k = 11
    assert system.state.x[0, 2] == pytest.approx(-9.81 * 1e-6 * k * (k + 1) / 2, rel=1e-12)
