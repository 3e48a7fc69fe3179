"""Stiff systems at large steps: each case asserts a number."""

import numpy as np
import pytest

from hairsim.scene.assemble import assemble
from hairsim.forces import Gravity, Springs
from hairsim.integrators import get
from hairsim.mesh import build_cloth, build_hair, build_volume, validate
from hairsim.mesh.generators import cloth_grid, helix_strands, straight_strands, tet_box
from hairsim.mesh.io import signed_volumes
from hairsim.stability import estimate_dt
from hairsim.state import State
from hairsim.system import System
from tests.analytic.systems import oscillator

G = 9.81
H = 1 / 60


def test_stiff_spring_is_damped_by_exactly_the_backward_euler_factor():
    ks, m = 1e8, 1.0
    w = np.sqrt(ks / m)
    system = oscillator(ks=ks, m=m, amplitude=0.1)
    energy = [system.energy()]
    for _ in range(8):
        system.advance(H, H, "implicit_euler")
        assert np.all(np.isfinite(system.state.x))
        energy.append(system.energy())
    ratio = np.sqrt(np.array(energy[1:]) / np.array(energy[:-1]))
    # backward Euler on a linear spring: |amplification| = (1 + h^2 w^2)^-1/2
    np.testing.assert_allclose(ratio[:4], (1 + H * H * w * w) ** -0.5, rtol=0.01)
    assert np.all(np.diff(energy) <= 1e-15 * energy[0])  # down to rounding, 25 decades below the start


def test_hanging_chain_with_heavy_tip_stretches_by_mass_below_g_over_ks():
    n, link, ks = 100, 0.01, 1e4
    x = np.zeros((n, 3))
    x[:, 2] = -link * np.arange(n)
    mass = np.full(n, 0.001)
    mass[-1] = 0.1  # tip: 100 times a link
    state = State(x, mass=mass)
    state.nail(0)
    idx = np.stack([np.arange(n - 1), np.arange(1, n)], 1)
    system = System(state, [Gravity(np.array([0, 0, -G])), Springs.from_positions(x, idx, ks, 0.5)])
    for _ in range(300):
        system.advance(H, H, "implicit_euler")
    assert system.kinetic_energy() < 1e-12
    stretch = np.linalg.norm(np.diff(system.state.x, axis=0), axis=1) - link
    below = np.cumsum(mass[::-1])[::-1][1:]  # mass below each segment
    np.testing.assert_allclose(stretch, below * G / ks, rtol=0.01)


def test_implicit_energy_never_increases_without_external_work():
    body = build_hair(validate(helix_strands([[0, 0, 0]], segments=15, radius=0.02)), density=1e-3,
                      stretch_stiffness=40.0, bending_stiffness=1e-5, twist_stiffness=1e-5, damping=0.0, air_drag=0.0)
    asm = assemble([body], gravity=(0, 0, -G))
    system = asm.system
    e = [system.energy()]
    for _ in range(120):
        system.advance(H, H, "implicit_euler")
        e.append(system.energy())
    assert np.all(np.diff(e) <= 1e-12 * abs(e[0]) + 1e-15)
    assert e[-1] < e[0]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["implicit_euler", "selle"])
def test_cloth_64_at_realistic_mass_hangs_from_two_corners_at_h_1_60(name):
    n = 64
    top = cloth_grid(n, n, 1.0, 1.0)
    top.points[:, 2] = top.points[:, 1]  # hang it vertically, in the x-z plane
    top.points[:, 1] = 0.0
    body = build_cloth(validate(top), density=0.15, stretch_stiffness=2000.0, bending_stiffness=1e-5, damping=2.5e-5)
    pins = [n * (n - 1), n * n - 1]  # the two top corners
    body.nailed = np.array(pins)
    asm = assemble([body])
    integrator = get(name)
    for _ in range(60):
        asm.system.advance(H, H, integrator)
    x = asm.system.state.x
    assert np.all(np.isfinite(x))
    assert np.all(x[:, 2] <= 1.0 + 1e-9)  # hangs below the pins
    strain = np.abs(body.springs["stretch"].strain(x))
    assert strain.mean() < 0.02
    assert asm.system.stats[0] <= 400  # selle: two solves


@pytest.mark.parametrize("integrator", ["symplectic_euler", "velocity_verlet", "rk4"])
def test_explicit_bounded_at_095_and_diverges_at_13_of_the_estimate(integrator, tmp_path):
    from hairsim.errors import SimulationDiverged
    from hairsim.diagnose import check

    def run(factor):
        x = np.zeros((10, 3))
        x[:, 0] = np.linspace(0, 0.9, 10)
        state = State(x, mass=0.01)
        state.nail(0)
        idx = np.stack([np.arange(9), np.arange(1, 10)], 1)
        system = System(state, [Gravity(np.array([0, 0, -G])), Springs.from_positions(x, idx, 1e4, 0.0)])
        dt = factor * estimate_dt(system, integrator, safety=1.0)
        for frame in range(1, 31):
            system.advance(400 * dt, dt, integrator)
            check(system, frame, dt, dt / factor)
        return system

    system = run(0.95)
    assert np.abs(system.state.x).max() < 2.0
    with pytest.raises(SimulationDiverged) as info:
        run(1.3)
    assert info.value.stable_dt is not None and info.value.worst


@pytest.mark.parametrize("name, sub", [("implicit_euler", 4), ("selle", 4), ("selle", 1)])
def test_straight_strand_with_virtual_particles_holds_up(name, sub):
    top = validate(straight_strands([[0, 0, 0]], direction=(1, 0, 0), length=0.3, segments=20))
    body = build_hair(top, density=1e-3, stretch_stiffness=50.0, bending_stiffness=4e-4, twist_stiffness=3e-4,
                      air_drag=0.0)  # a stiff rod: static tip droop w L^4 / (8 EI) = 25 mm
    asm = assemble([body], drag=0.2)
    tips = []
    for _ in range(90):
        asm.system.advance(H, H / sub, name)
        tips.append(asm.system.state.x[20, 2])
    assert np.all(np.isfinite(asm.system.state.x))
    assert -0.3 * 0.3 < min(tips) and max(tips) < 0.01  # does not collapse or flip over


@pytest.mark.parametrize("how", ["squash", "invert"])
def test_flattened_or_inverted_tetrahedra_recover_within_a_second(how):
    top = validate(tet_box(2, size=(0.1, 0.1, 0.1)))
    body = build_volume(top, density=1000.0, youngs_modulus=5e5, damping=2e-3)
    asm = assemble([body], gravity=(0, 0, 0))
    x = asm.system.state.x
    if how == "squash":
        x[:, 2] = 0.05  # every tet has zero volume
    else:
        x[:, 2] = 0.1 - x[:, 2]  # mirrored: every tet inverted
    for _ in range(60):
        asm.system.advance(H, H / 4, "implicit_euler")
    vol = signed_volumes(asm.system.state.x, top.tetra)
    assert np.all(vol > 0)


@pytest.mark.slow
def test_implicit_agrees_with_rk4_at_tiny_steps_on_a_damped_strand():
    def final(integrator, dt):
        body = build_hair(validate(helix_strands([[0, 0, 0]], segments=8, radius=0.02)), density=1e-3,
                          stretch_stiffness=10.0, bending_stiffness=1e-5, twist_stiffness=1e-5, damping=2e-4)
        asm = assemble([body])
        asm.system.advance(0.1, dt, integrator)
        return asm.system.state.x.copy()

    ref = final("rk4", 2e-6)
    for name in ("implicit_euler", "selle"):
        assert np.abs(final(name, 2e-6) - ref).max() < 1e-4  # first order: h = 2e-6 over 0.1 s
    assert np.abs(ref - final("rk4", 4e-6)).max() < 1e-9
