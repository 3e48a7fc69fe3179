"""Stable step estimates, against closed forms and against actual runs."""

import numpy as np
import pytest

from hairsim.forces import Gravity, Springs
from hairsim.mesh.generators import grid_points, grid_springs
from hairsim.stability import critical_dt, estimate_dt, stiffest_mode
from hairsim.state import State
from hairsim.system import System
from tests.analytic.systems import oscillator


def bench_cloth(n, ks=5000.0, kd=1.0):
    x = grid_points(n, n, 1.0, 1.0)
    state = State(x, mass=1.0 / n**2)
    state.nail([0, n - 1])
    idx = np.concatenate(list(grid_springs(n, n).values()))
    return System(state, [Gravity(np.array([0.0, 0.0, -9.81])), Springs.from_positions(x, idx, ks, kd)])


def test_oscillator_mode_is_ks_over_m():
    lam, gamma = stiffest_mode(oscillator(ks=100.0, m=2.0, kd=0.4))
    assert lam == pytest.approx(50.0, rel=1e-10)
    assert gamma == pytest.approx(0.2, rel=1e-10)


@pytest.mark.parametrize("name, w_h", [("symplectic_euler", 2.0), ("velocity_verlet", 2.0),
                                       ("rk4", 2.0 * np.sqrt(2.0))])
def test_undamped_limits_on_the_imaginary_axis(name, w_h):
    # textbook limits: w h < 2 (symplectic Euler, Verlet), w h < 2 sqrt 2 (RK4)
    w = 10.0
    assert critical_dt(name, w * w, 0.0) * w == pytest.approx(w_h, rel=1e-6)


def test_forward_euler_has_no_stable_step_without_damping():
    assert critical_dt("explicit_euler", 100.0, 0.0) == 0.0
    assert critical_dt("midpoint", 100.0, 0.0) == 0.0


def test_benchmark_cloth_matches_the_published_closed_form():
    # shared/bench-cloth-problem.md: lam = 10.1 ks/m for all N; dt_crit 1.43e-4 at N = 32
    system = bench_cloth(32)
    lam, gamma = stiffest_mode(system, iterations=200)
    m = 1.0 / 32**2
    assert lam / (5000.0 / m) == pytest.approx(10.1, abs=0.05)
    assert gamma / lam == pytest.approx(1.0 / 5000.0, rel=1e-3)  # C = (kd/ks) K
    a = gamma / lam
    closed = -a + np.sqrt(a * a + 4.0 / lam)
    assert critical_dt("symplectic_euler", lam, gamma) == pytest.approx(closed, rel=1e-6)
    assert closed == pytest.approx(1.43e-4, rel=0.01)


@pytest.mark.parametrize("factor, blows_up", [(0.95, False), (1.05, True)])
def test_benchmark_cloth_blows_up_just_above_the_estimate(factor, blows_up):
    system = bench_cloth(32)
    dt = factor * estimate_dt(system, "symplectic_euler", safety=1.0)
    system.advance(4000 * dt, dt, "symplectic_euler")
    x = system.state.x
    bad = not np.all(np.isfinite(x)) or np.abs(x).max() > 10.0
    assert bad == blows_up


# -- zero stiffnesses bound nothing (issue 18) -------------------------------------------------
@pytest.mark.parametrize("lam", [0.0, 1e-30, 1e-12, 1e-6, -1e-20])
def test_a_vanishing_stiffness_leaves_the_damping_bound(lam):
    """Symplectic Euler is stable for lam h^2 + 2 gamma h <= 4, h = 4 / (gamma + sqrt(gamma^2
    + 4 lam)): 2 / gamma as lam -> 0. Explicit Euler on the overdamped mode (eigenvalues
    (-gamma +- sqrt(gamma^2 - 4 lam)) / 2) needs h |mu| <= 2 for the fast one. Both were
    0 s for any tiny lam > 0 (the search started at 1e-3 / sqrt(lam), far beyond the
    damping's bound); a negative lam is rounding noise, no stiffness."""
    gamma, k = 20.0, max(lam, 0.0)
    symplectic = 4.0 / (gamma + np.sqrt(gamma * gamma + 4.0 * k))
    assert critical_dt("symplectic_euler", lam, gamma) == pytest.approx(symplectic, rel=1e-9)
    euler = 4.0 / (gamma + np.sqrt(gamma * gamma - 4.0 * k))
    assert critical_dt("explicit_euler", lam, gamma) == pytest.approx(euler, rel=1e-9)


def test_nothing_bounds_the_step_without_stiffness_or_damping():
    for name in ("symplectic_euler", "rk4", "explicit_euler", "midpoint", "velocity_verlet"):
        assert critical_dt(name, 0.0, 0.0) == np.inf
        assert critical_dt(name, -1e-20, 0.0) == np.inf  # rounding noise is no stiffness


def _hair(stretch, air_drag):
    from hairsim.mesh import build_hair
    from hairsim.mesh.topology import Topology
    from hairsim.scene.assemble import assemble

    top = Topology(np.array([[0.01 * i, 0.0, 0.0] for i in range(6)]), lines=[[i, i + 1] for i in range(5)])
    body = build_hair(top, stretch_stiffness=stretch, bending_stiffness=0.0, twist_stiffness=0.0, damping=0.0,
                      air_drag=air_drag, density=1e-5)
    return assemble([body]).system


def test_a_hair_without_stiffness_is_bounded_by_its_air_drag_only():
    """No bending, no twist, a vanishing stretch stiffness (1e-20 N): only the air drag
    bounds the step. Per unit length 2e-4 N s/m^2 on 1e-5 kg/m is a damping rate of 20/s on
    every particle: symplectic Euler's bound 2/20 = 0.1 s."""
    for name, bound in (("symplectic_euler", 0.1), ("velocity_verlet", 0.2)):
        assert estimate_dt(_hair(1e-20, 2e-4), name, safety=1.0) == pytest.approx(bound, rel=1e-6)
        assert estimate_dt(_hair(0.0, 0.0), name, safety=1.0) == np.inf


HAIR_SCENE = """[simulation]
duration = 0.1
dt = 1e-3
integrator = "symplectic_euler"

[[object]]
name = "hair"
kind = "hair"
generate = { type = "head", count = 3, radius = 0.1, length = 0.05, segments = 4 }
stretch_stiffness = 1e-20
bending_stiffness = 0.0
twist_stiffness = 0.0
damping = 0.0
air_drag = 2e-4
density = 1e-5
"""
LOOSE_CHAIN = """[simulation]
duration = 0.1
dt = 1e-3
integrator = "symplectic_euler"

[[object]]
kind = "particles"
points = [[0, 0, 0], [0, 0, -0.1], [0, 0, -0.2]]
springs = [[0, 1], [1, 2]]
ks = 0.0
kd = 0.0
nail = [0]
"""


@pytest.mark.parametrize("text, line", [
    (LOOSE_CHAIN, "stable dt estimate for symplectic_euler: no stiffness or damping bounds the step"),
    (HAIR_SCENE, "stable dt estimate for symplectic_euler: 0.1 s (dt = 0.001 s: ok)")])  # was "0 s"
def test_check_without_stiffness(tmp_path, capsys, text, line):
    """A hair without bending or twist stiffness and a vanishing stretch stiffness is
    bounded by its air drag alone (20/s: 0.1 s); springs without stiffness or damping by
    nothing."""
    from hairsim.cli import main

    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    assert main(["check", str(scene)]) == 0
    out = capsys.readouterr().out
    estimates = [s.strip() for s in out.splitlines() if "stable dt estimate" in s]
    assert estimates == ([line] if line else []), out
