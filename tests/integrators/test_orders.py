"""Integrators against the exact harmonic oscillator: accuracy, order, energy."""

import numpy as np
import pytest

from hairsim.integrators import INTEGRATORS
from tests.analytic.systems import oscillator, oscillator_exact, run

ORDERS = {"explicit_euler": 1, "midpoint": 2, "rk4": 4, "symplectic_euler": 1, "velocity_verlet": 2,
          "implicit_euler": 1, "baraff_witkin": 1, "selle": 1}
EXPLICIT = [name for name in ORDERS if name not in ("implicit_euler", "baraff_witkin", "selle")]  # these also have a Python path
# Coarsest dt of each sweep, chosen inside the asymptotic regime (w = 10 rad/s).
SWEEP_START = {"explicit_euler": 1e-3, "midpoint": 2e-3, "rk4": 2e-2, "symplectic_euler": 2e-3,
               "velocity_verlet": 4e-3, "implicit_euler": 1e-3, "baraff_witkin": 1e-3, "selle": 1e-3}


def test_every_integrator_is_tested():
    assert set(ORDERS) == set(INTEGRATORS)


class _UserForce:
    """A force written in Python (it adds nothing): the njit substep loop calls it through
    object mode, as it would a user's own force object."""

    conservative = True

    def accumulate(self, x, v, t, f):
        pass

    def energy(self, x, t=0.0):
        return 0.0


def _python_path(system):
    """Add a Python force object to the system."""
    from hairsim.forces.python import PythonPacked

    system.forces.append(_UserForce())
    system.forces_changed()
    assert any(isinstance(f, PythonPacked) for f in system.packed.forces)
    return system


@pytest.mark.parametrize("name, path", [(n, p) for n in ORDERS for p in ("njit", "python")
                                        if p == "njit" or n in EXPLICIT])
def test_spring_mass_matches_cosine(name, path):
    dt = 1e-4 if ORDERS[name] > 1 else 1e-5
    system = oscillator()
    if path == "python":
        _python_path(system)
        dt *= 10  # keep the Python loop short; tolerance below scales with the order
    run(system, name, t_end=0.5, dt=dt, frame_dt=0.05)
    err = abs(system.state.x[1, 0] - oscillator_exact(system.t))
    tol = {1: 5e-3, 2: 1e-5, 4: 1e-9}[ORDERS[name]]
    assert err < tol
    assert system.state.x[0].tolist() == [0.0, 0.0, 0.0]  # the nail holds exactly


@pytest.mark.parametrize("kd", [0.0, 0.7])
@pytest.mark.parametrize("name", EXPLICIT)
def test_a_python_force_that_adds_nothing_changes_no_bit(name, kd):
    a, b = oscillator(kd=kd), _python_path(oscillator(kd=kd))
    for s in (a, b):
        run(s, name, t_end=0.2, dt=1e-3, frame_dt=0.05)
    assert np.array_equal(a.state.y, b.state.y)


@pytest.mark.parametrize("kd", [0.0, 0.7])
def test_witkin_interface_drives_an_external_solver_to_the_same_bits(kd):
    """A Runge-Kutta solver that sees only dim, get_state, set_state and derivative
    (Witkin's interface) takes exactly the built-in rk4's steps."""
    a, b = oscillator(kd=kd), oscillator(kd=kd)
    h = 1e-3
    for _ in range(200):
        a.advance(h, h, "rk4")
    y = np.empty(b.dim)
    for _ in range(200):
        b.get_state(y)
        t = b.t
        k1 = b.derivative(y, t)
        k2 = b.derivative(y + 0.5 * h * k1, t + 0.5 * h)
        k3 = b.derivative(y + 0.5 * h * k2, t + 0.5 * h)
        k4 = b.derivative(y + h * k3, t + h)
        b.set_state(y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4))
        b.t = t + h
    assert b.dim == 6 * b.state.n
    assert np.array_equal(a.state.y, b.state.y)


@pytest.mark.parametrize("name, order", ORDERS.items())
def test_convergence_order(name, order):
    dts = SWEEP_START[name] / np.array([1.0, 2.0, 4.0, 8.0])
    errors = []
    for dt in dts:
        system = run(oscillator(), name, t_end=2.0, dt=dt)
        errors.append(abs(system.state.x[1, 0] - oscillator_exact(2.0)))
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert slope == pytest.approx(order, abs=0.3)


def _energy_history(name, w_h, periods, samples_per_period=8):
    ks, m = 100.0, 1.0
    w = np.sqrt(ks / m)
    h = w_h / w
    period = 2 * np.pi / w
    system = oscillator(ks=ks, m=m)
    frame_steps = max(1, int(round(period / h / samples_per_period)))
    nframes = int(periods * period / (frame_steps * h))
    e = np.empty(nframes + 1)
    e[0] = system.energy()
    for k in range(nframes):
        system.advance(frame_steps * h, h, name)
        e[k + 1] = system.energy()
    times = np.arange(nframes + 1) * frame_steps * h
    return e, times, period


# Relative energy swing (max - min) / E0 for x'' = -w^2 x started at rest, c = w h.
# Symplectic Euler conserves v^2 + u^2 - c u v (u = w x): the swing is c / (1 - c^2/4).
# Stoermer-Verlet's shadow energy gives a swing of c^2 / 4 to leading order.
SWING = {"symplectic_euler": lambda c: c / (1 - c * c / 4), "velocity_verlet": lambda c: c * c / 4}


@pytest.mark.slow
@pytest.mark.parametrize("name", SWING)
def test_symplectic_energy_has_no_drift(name):
    w_h = 0.1
    e, times, period = _energy_history(name, w_h, periods=10_000)
    first = e[times < 100 * period].mean()
    last = e[times > times[-1] - 100 * period].mean()
    assert abs(last - first) / first < 1e-3
    swing = (e.max() - e.min()) / e[0]
    assert swing == pytest.approx(SWING[name](w_h), rel=0.01)


def test_explicit_euler_energy_grows_by_one_plus_w2h2_per_step():
    # For x'' = -w^2 x, Euler's step multiplies 1/2 (v^2 + w^2 x^2) by exactly (1 + w^2 h^2).
    ks, m = 100.0, 1.0
    w = np.sqrt(ks / m)
    h = 0.1 / w
    system = oscillator(ks=ks, m=m)
    e0 = system.energy()
    steps = 400  # amplitude grows to 0.1 * 1.01^200 = 0.73 < rest length: spring stays linear
    system.advance(steps * h, h, "explicit_euler")
    growth = system.energy() / e0
    assert growth == pytest.approx((1 + (w * h) ** 2) ** steps, rel=1e-9)
    assert growth > 50


@pytest.mark.parametrize("name", ORDERS)
def test_parallel_two_pass_kernels_match_serial_scatter(name):
    """Every integrator on a cloth big enough for the parallel kernels agrees with the
    serial scatter kernel (same law, different summation order: not bitwise)."""
    from hairsim.forces import Gravity, Springs
    from hairsim.mesh.generators import grid_points, grid_springs
    from hairsim.state import State
    from hairsim.system import System

    n = 24
    x = grid_points(n, n, 1.0, 1.0)
    idx = np.concatenate(list(grid_springs(n, n).values()))
    finals = []
    for kernel in ("serial", "parallel"):
        state = State(x, mass=1.0 / n**2)
        state.nail([0, n - 1])
        springs = Springs.from_positions(x, idx, 500.0, 0.1, kernel=kernel)
        system = System(state, [Gravity(np.array([0, 0, -9.81])), springs])
        system.advance(0.01, 1e-4, name)
        assert np.all(np.isfinite(state.y))
        finals.append(state.y.copy())
    assert np.abs(finals[0][:n * n, 2]).max() > 1e-4  # it moved
    np.testing.assert_allclose(finals[1], finals[0], rtol=0, atol=1e-12)


def test_velocity_verlet_is_first_order_once_a_force_depends_on_velocity():
    """What its docstring and the README say: a damped oscillator fits order 1, not 2."""
    ks, m, kd, a = 100.0, 1.0, 2.0, 0.1
    w0 = np.sqrt(ks / m)
    zeta = kd / (2 * m * w0)
    wd = w0 * np.sqrt(1 - zeta**2)
    t_end = 2.0
    exact = 1.0 + a * np.exp(-zeta * w0 * t_end) * (np.cos(wd * t_end) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t_end))
    dts = 4e-3 / np.array([1.0, 2.0, 4.0, 8.0])
    errors = [abs(run(oscillator(ks=ks, m=m, kd=kd), "velocity_verlet", t_end=t_end, dt=dt).state.x[1, 0] - exact)
              for dt in dts]
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.3)
