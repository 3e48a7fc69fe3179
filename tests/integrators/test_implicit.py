"""implicit_euler solves backward Euler to its tolerance (Newton on the incremental
potential); baraff_witkin is the one linearised step. References are written here in
NumPy, independently of the package."""

import numpy as np
import pytest

from hairsim.forces import Gravity, Springs
from hairsim.integrators import get
from hairsim.state import State
from hairsim.system import System

G = 9.81
H = 1 / 60


def _pendulum(w2, length=1.0):
    """A unit mass on a spring of ks/m = w2 from a nailed origin, released horizontally."""
    state = State([[0.0, 0.0, 0.0], [length, 0.0, 0.0]], mass=1.0)
    state.nail(0)
    return System(state, [Gravity(np.array([0.0, 0.0, -G])), Springs(np.array([[0, 1]]), [length], [w2], [0.0])])


def _backward_euler(w2, h, steps, length=1.0):
    """The converged backward Euler steps of the same pendulum, by dense Newton to 1e-13."""
    x, v = np.array([length, 0.0, 0.0]), np.zeros(3)
    grav = np.array([0.0, 0.0, -G])
    out = [x.copy()]
    for _ in range(steps):
        v1 = v.copy()
        for _ in range(100):
            x1 = x + h * v1
            r = np.linalg.norm(x1)
            d = x1 / r
            res = v1 - v - h * (-w2 * (r - length) * d + grav)
            if np.linalg.norm(res) < 1e-13:
                break
            k = w2 * np.outer(d, d) + w2 * (1 - length / r) * (np.eye(3) - np.outer(d, d))
            v1 -= np.linalg.solve(np.eye(3) + h * h * k, res)
        v, x = v1, x + h * v1
        out.append(x.copy())
    return np.array(out)


def _peaks(xs, count=2):
    """The first swing amplitudes [deg] from the downward vertical."""
    a = np.abs(np.degrees(np.arctan2(xs[:, 0], -xs[:, 2])))
    return [a[i] for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] > a[i + 1]][:count]


def _swing(system, integrator, steps, h=H):
    xs = [system.state.x[1].copy()]
    for _ in range(steps):
        system.advance(h, h, integrator)
        xs.append(system.state.x[1].copy())
    return np.array(xs)


@pytest.mark.parametrize("w2", [1e4, 1e6])
def test_pendulum_swings_as_converged_backward_euler(w2):
    steps = 360  # 6 s: two full swings and more
    reference = _peaks(_backward_euler(w2, H, steps))
    assert len(reference) == 2 and 50 < reference[1] < reference[0] < 85  # backward Euler damps the swing
    got = _peaks(_swing(_pendulum(w2), get("implicit_euler"), steps))
    assert got == pytest.approx(reference, rel=0.05)


def test_one_linearised_step_damps_far_more_than_backward_euler():
    """The documented weakness of the Baraff-Witkin step, which keeps its own name."""
    steps = 360
    reference = _peaks(_backward_euler(1e6, H, steps))
    got = _peaks(_swing(_pendulum(1e6), get("baraff_witkin"), steps))
    assert got[0] < 0.5 * reference[0]


def test_newton_reports_iterations_and_its_residual():
    system = _pendulum(1e6)
    integrator = get("implicit_euler", tol=1e-6)
    system.advance(H, H, integrator)
    cg, residual, capped, newton, extra = system.stats[:5]
    assert newton >= 2 and cg >= newton  # a nonlinear step: more than one Newton iteration
    assert residual <= 1e-6 and capped == 0 and extra == 0


def test_capped_newton_is_counted():
    system = _pendulum(1e6)
    integrator = get("implicit_euler", tol=1e-12, newton_iterations=1)
    system.advance(H, H, integrator)
    assert system.stats[2] == 1 and system.stats[1] > 1e-12


def test_stiff_swinging_chain_never_gains_energy():
    """Released horizontally at rest, undamped: backward Euler only loses energy."""
    n, link, m = 10, 0.1, 0.01
    x = np.zeros((n, 3))
    x[:, 0] = link * np.arange(n)
    state = State(x, mass=m)
    state.nail(0)
    idx = np.stack([np.arange(n - 1), np.arange(1, n)], 1)
    system = System(state, [Gravity(np.array([0, 0, -G])), Springs.from_positions(x, idx, 1e5, 0.0)])
    e0 = system.energy()
    integrator = get("implicit_euler")
    previous = e0
    for _ in range(60):
        system.advance(1 / 30, 1 / 120, integrator)
        e = system.energy()
        assert e <= previous + 1e-9 * abs(e0) + 1e-12
        previous = e
    assert system.stats[2] == 0
