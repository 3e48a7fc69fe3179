"""Colliders: restitution, resting and sliding contact, no tunnelling, moving spheres."""

import numpy as np
import pytest

from hairsim.scene.assemble import assemble
from hairsim.collide import Plane, Sphere, distances, pack
from hairsim.forces import Gravity
from hairsim.mesh import build_cloth, build_hair, validate
from hairsim.mesh.generators import cloth_grid, straight_strands
from hairsim.mesh.material import preset
from hairsim.state import State
from hairsim.system import System
from hairsim.stability import estimate_dt

G = 9.81


def ball(z0, colliders, v0=(0.0, 0.0, 0.0), x0=(0.0, 0.0, 0.0)):
    state = State([[x0[0], x0[1], z0]], v=[v0], mass=0.1)
    return System(state, [Gravity(np.array([0.0, 0.0, -G]))], colliders=colliders)


@pytest.mark.parametrize("integrator", ["symplectic_euler", "rk4", "velocity_verlet", "implicit_euler"])
@pytest.mark.parametrize("kr", [1.0, 0.5, 0.0])
def test_bounce_rebounds_to_kr_squared_h(kr, integrator):
    h0 = 1.0
    system = ball(h0, [Plane(restitution=kr)])
    t_fall = np.sqrt(2 * h0 / G)
    heights, hit = [], False
    for _ in range(int((t_fall * (1 + 2 * kr) + 0.2) / 0.005)):
        system.advance(0.005, 1e-4, integrator)
        z = system.state.x[0, 2]
        assert z >= 0.0  # never below the floor
        hit = hit or system.t > t_fall + 0.01  # past the impact
        if hit:
            heights.append(z)
    rebound = max(heights)
    if kr == 0:
        assert rebound < 1e-3
    else:
        assert rebound == pytest.approx(kr**2 * h0, rel=0.02)


@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler"])
def test_resting_particle_neither_sinks_nor_jitters(integrator):
    eps = 1e-4
    system = ball(0.0, [Plane(eps=eps, restitution=0.5)])
    speeds = []
    for _ in range(300):  # 10 s
        system.advance(1 / 30, 1e-3, integrator)
        speeds.append(np.abs(system.state.v[0]).max())
        assert abs(system.state.x[0, 2]) <= eps
    assert max(speeds) <= 1e-9


def _tilted(theta_deg, mu):
    theta = np.radians(theta_deg)
    normal = (0.0, -np.sin(theta), np.cos(theta))  # slope rising along +y, falling along -y
    return ball(0.0, [Plane(normal=normal, friction=mu)]), theta


FRICTION_INTEGRATORS = ["symplectic_euler", "implicit_euler", "baraff_witkin", "selle"]


@pytest.mark.parametrize("integrator", FRICTION_INTEGRATORS)
def test_static_friction_holds_on_a_slope(integrator):
    system, theta = _tilted(20.0, mu=0.5)  # tan 20 deg = 0.364 < 0.5
    for _ in range(60):
        system.advance(1 / 30, 1e-3, integrator)
    assert np.abs(system.state.x[0]).max() < 1e-9
    assert np.abs(system.state.v[0]).max() < 1e-9


@pytest.mark.parametrize("integrator", FRICTION_INTEGRATORS)
def test_kinetic_friction_slides_at_g_sin_minus_mu_cos(integrator):
    """Coulomb sliding: a = g (sin theta - mu cos theta) along the slope, for the collision
    response of the explicit integrators and the friction filter of the implicit solves."""
    mu = 0.2
    system, theta = _tilted(30.0, mu)
    t_end = 1.0
    for _ in range(30):
        system.advance(t_end / 30, 1e-4 if integrator == "symplectic_euler" else 1e-3, integrator)
    a = G * (np.sin(theta) - mu * np.cos(theta))
    travelled = np.linalg.norm(system.state.x[0])
    assert travelled == pytest.approx(0.5 * a * t_end**2, rel=0.02)
    assert np.linalg.norm(system.state.v[0]) == pytest.approx(a * t_end, rel=0.02)
    assert abs(np.dot(system.state.x[0], (0.0, -np.sin(theta), np.cos(theta)))) < 1e-9  # on the plane


@pytest.mark.parametrize("collider", [Plane(), Sphere(center=(0.0, 0.0, -0.5), radius=0.5)])
def test_fast_particle_does_not_tunnel(collider):
    # 200 m/s straight down, one substep per frame at 1/60 s: it moves 3.3 m per step
    system = ball(1.0, [collider], v0=(0.0, 0.0, -200.0))
    for _ in range(30):
        system.advance(1 / 60, 1 / 60, "symplectic_euler")
        d = distances(pack([collider]), system.state.x)
        assert d.min() >= -1e-12


def test_cloth_draped_over_a_sphere_never_enters_it():
    r, eps = 0.3, 1e-4
    top = cloth_grid(20, 20, 1.0, 1.0)
    top.points[:, :2] -= 0.5
    top.points[:, 2] = 0.4
    body = build_cloth(validate(top), density=0.2, stretch_stiffness=500.0, bending_stiffness=1e-5, damping=2e-5)
    sphere = Sphere(center=(0.0, 0.0, 0.0), radius=r, friction=0.3, eps=eps)
    asm = assemble([body], drag=1e-4)
    asm.system.colliders.append(sphere)
    asm.system.forces_changed()
    dt = estimate_dt(asm.system, "symplectic_euler")
    touched = False
    for _ in range(40):
        asm.system.advance(1 / 60, dt, "symplectic_euler")
        d = np.linalg.norm(asm.system.state.x, axis=1) - r
        assert d.min() > -eps
        touched = touched or d.min() < 1e-3
    assert touched and np.all(np.isfinite(asm.system.state.x))


def test_moving_sphere_pushes_every_hair_particle_out():
    roots = np.stack([np.linspace(-0.1, 0.1, 5), np.zeros(5), np.zeros(5)], axis=1)
    body = build_hair(validate(straight_strands(roots, length=0.3, segments=15)), stretch_stiffness=2.0,
                      bending_stiffness=1e-6, twist_stiffness=1e-6, damping=1e-5)
    asm = assemble([body], drag=0.5)
    r = 0.06
    sphere = Sphere(center=(-0.4, 0.0, -0.2), radius=r, times=(0.0, 1.0), centers=((-0.4, 0, -0.2), (0.4, 0, -0.2)))
    asm.system.colliders.append(sphere)
    asm.system.forces_changed()
    col = pack([sphere])
    dt = estimate_dt(asm.system, "symplectic_euler")
    start = asm.system.state.x[: asm.n_written].copy()
    pushed = 0.0
    for frame in range(30):
        asm.system.advance(1 / 30, dt, "symplectic_euler")
        d = distances(col, asm.system.state.x[: asm.n_written], asm.system.t)
        assert d.min() > -1e-9
        pushed = max(pushed, np.abs(asm.system.state.x[: asm.n_written] - start).max())
    assert pushed > 0.02  # the sweep really moved hair


@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler", "selle"])
def test_bouncing_particle_comes_to_rest(integrator):
    """With k_r = 0.5 the bounces shrink geometrically until they are slower than the
    bounce threshold, and then the particle rests: |v| <= 1e-6 m/s within 3 s."""
    system = ball(0.2, [Plane(restitution=0.5)])
    bounced = False
    for _ in range(90):
        system.advance(1 / 30, 1 / 240, integrator)
        bounced = bounced or system.state.v[0, 2] > 0.5
        assert system.state.x[0, 2] >= -1e-12
    assert bounced and np.abs(system.state.v[0]).max() <= 1e-6


@pytest.mark.parametrize("h", [1e-4, 1 / 240, 1 / 60])
@pytest.mark.parametrize("integrator", ["symplectic_euler", "implicit_euler"])
def test_bouncing_particle_sticks_on_a_slope(h, integrator):
    """20 degree slope, mu = 0.5 > tan 20, k_r = 0.5: after landing it moves under 1 mm in
    5 s (it used to creep at up to 19 mm/s, bouncing on every substep)."""
    theta = np.radians(20.0)
    normal = (0.0, -np.sin(theta), np.cos(theta))
    system = ball(0.05, [Plane(normal=normal, friction=0.5, restitution=0.5)])
    for _ in range(30):  # 1 s: falls 5 cm, lands, bounces out
        system.advance(1 / 30, h, integrator)
    landed = system.state.x[0].copy()
    for _ in range(150):
        system.advance(1 / 30, h, integrator)
    assert np.linalg.norm(system.state.x[0] - landed) < 1e-3


def test_bounce_threshold_makes_slow_impacts_inelastic():
    fast = ball(0.01, [Plane(restitution=1.0, bounce_threshold=0.2)], v0=(0.0, 0.0, -1.0))
    slow = ball(0.01, [Plane(restitution=1.0, bounce_threshold=2.0)], v0=(0.0, 0.0, -1.0))
    for system in (fast, slow):
        for _ in range(3):
            system.advance(1 / 100, 1e-4, "symplectic_euler")
    assert fast.state.v[0, 2] > 0.8  # bounced back at about 1 m/s (less the 2 cm/s g takes after)
    assert abs(slow.state.v[0, 2]) < 1e-9  # stopped: 1 m/s is under its threshold


@pytest.mark.parametrize("integrator", ["implicit_euler", "selle"])
def test_straight_strand_rests_on_a_sphere_with_its_visible_particles(integrator):
    """The frame particles pass through colliders, so the written strand itself touches:
    within eps + 0.5 mm of the surface where it drapes, never inside."""
    r, eps = 0.1, 1e-4
    root = np.array([[-0.15, 0.0, 0.12]])
    strands = straight_strands(root, length=0.3, segments=30, direction=(1.0, 0.0, 0.0))
    body = build_hair(validate(strands), **preset("human_hair", "hair"))
    asm = assemble([body], drag=2.0)
    asm.system.colliders.append(Sphere(center=(0.0, 0.0, 0.0), radius=r, eps=eps, friction=0.3))
    asm.system.forces_changed()
    for _ in range(60):
        asm.system.advance(1 / 30, 1 / 240, integrator)
    d = np.linalg.norm(asm.system.state.x[: asm.n_written], axis=1) - r
    assert d.min() > -1e-9
    touching = d < 0.02
    assert touching.sum() >= 3
    assert d[touching].min() <= eps + 5e-4
