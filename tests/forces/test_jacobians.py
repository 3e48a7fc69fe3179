"""Every force's Jacobian blocks against central finite differences of its own force, in
x and in v. A registered force without a case here fails the first test.

K is -df/dx at v = 0: the damping force's own dependence on x (through the spring
directions) is left out, as Baraff & Witkin 1998 do; C = -df/dv is exact at any v."""

import numpy as np
import pytest

from hairsim.forces import (AirDrag, AltitudeSprings, Attractor, Drag, Gravity, MouseSprings, Springs, VolumeSprings,
                            Vortex, Wind)
from hairsim.forces.altitude import tetrahedron_terms
from hairsim.forces.protocol import ACCUMULATE
from hairsim.linalg.blocks import dense

RNG = np.random.default_rng(11)
N = 8


def _springs_stretched():
    """Springs all longer than their rest length: there the clamped (positive) stiffness
    is the exact Jacobian."""
    x = RNG.normal(size=(N, 3))
    idx = np.array([RNG.choice(N, 2, replace=False) for _ in range(14)])
    length = np.linalg.norm(x[idx[:, 0]] - x[idx[:, 1]], axis=1)
    return x, Springs(idx, 0.6 * length, RNG.uniform(1, 50, len(idx)), RNG.uniform(0.1, 2, len(idx)))


def _altitude_at_rest():
    """Altitude springs at their rest altitudes: there the Gauss-Newton stiffness is exact."""
    x = RNG.normal(size=(N, 3))
    idx, kind = tetrahedron_terms(np.array([[0, 1, 2, 3], [2, 4, 5, 6], [1, 5, 6, 7]]))
    return x, AltitudeSprings.from_positions(x, idx, kind, RNG.uniform(1, 30, len(idx)), RNG.uniform(0.1, 1, len(idx)))


def _volumes_at_rest():
    """Volume springs at their rest volumes: there the Gauss-Newton stiffness is exact."""
    x = RNG.normal(size=(N, 3))
    tets = np.array([[0, 1, 2, 3], [2, 4, 5, 6], [1, 5, 6, 7], [0, 3, 7, 4]])
    return x, VolumeSprings.from_positions(x, tets, RNG.uniform(1, 30, 4), RNG.uniform(0.1, 1, 4))


def _mouse():
    x = RNG.normal(size=(N, 3))
    targets = {1: (30.0, 0.7, np.array([0.0, 1.0]), RNG.normal(size=(2, 3))), 5: (12.0, 0.2, np.array([0.2]),
                                                                                 RNG.normal(size=(1, 3)))}
    return x, MouseSprings.from_targets(targets)


CASES = {
    "air": lambda: (RNG.normal(size=(N, 3)), AirDrag(np.arange(N), RNG.uniform(0.1, 1.0, N), False, np.zeros((0, 3)),
                                                    Wind(direction=(0, 1, 1), speed=2.0).params.reshape(1, -1))),
    "springs": _springs_stretched,
    "altitude": _altitude_at_rest,
    "volume": _volumes_at_rest,
    "mouse": _mouse,
    "drag": lambda: (RNG.normal(size=(N, 3)), Drag(RNG.uniform(0, 2, N))),
    "gravity": lambda: (RNG.normal(size=(N, 3)), Gravity(np.array([0.1, -0.2, -9.81]), RNG.uniform(0.5, 2, N))),
    "wind": lambda: (RNG.normal(size=(N, 3)), Wind(direction=(1, 2, 0), speed=3.0, mode="force")),
    "vortex": lambda: (RNG.normal(size=(N, 3)), Vortex(center=(0.1, 0, 0), mode="force")),
    "attractor": lambda: (RNG.normal(size=(N, 3)), Attractor(center=(0, 0.3, 0))),
}
#: Forces with no Jacobian: the implicit integrators treat them explicitly.
EXPLICIT = {"wind", "vortex", "attractor"}


def _force(force, x, v, t=0.4):
    f = np.zeros_like(x)
    force.accumulate(x, v, t, f, m=getattr(force, "mass", None))
    return f


def _fd(force, x, v, wrt, eps=1e-6):
    """-d f / d (x or v) by central differences, (3n, 3n)."""
    out = np.zeros((x.size, x.size))
    for col in range(x.size):
        i, c = divmod(col, 3)
        plus, minus = (x.copy(), x.copy()) if wrt == "x" else (v.copy(), v.copy())
        plus[i, c] += eps
        minus[i, c] -= eps
        args_p = (plus, v) if wrt == "x" else (x, plus)
        args_m = (minus, v) if wrt == "x" else (x, minus)
        out[:, col] = -(_force(force, *args_p) - _force(force, *args_m)).reshape(-1) / (2 * eps)
    return out


def test_every_registered_force_has_a_case():
    names = {cls.__name__ for cls in ACCUMULATE.impls}
    covered = {type(CASES[k]()[1].pack({})).__name__ for k in CASES}
    assert names - {"PythonPacked"} <= covered


@pytest.mark.parametrize("name", sorted(CASES))
def test_jacobian_blocks_match_finite_differences_in_x_and_v(name):
    x, force = CASES[name]()
    v = RNG.normal(size=x.shape)
    blocks = force.jacobian(x, v, t=0.4, m=getattr(force, "mass", None))
    K, C = dense(blocks, N, hk=1.0, hd=0.0), dense(blocks, N, hk=0.0, hd=1.0)
    if name in EXPLICIT:
        assert not np.any(K) and not np.any(C)
        return
    scale = max(1.0, np.abs(K).max(), np.abs(C).max())
    np.testing.assert_allclose(K, _fd(force, x, np.zeros_like(v), "x"), atol=2e-6 * scale, rtol=0)
    np.testing.assert_allclose(C, _fd(force, x, v, "v"), atol=2e-6 * scale, rtol=0)


def test_a_compressed_spring_keeps_a_positive_stiffness():
    """Compressed, the exact Jacobian has a negative transverse part; the blocks clamp it to
    0, so the system matrix stays positive definite (Choi & Ko 2002)."""
    x = np.array([[0.0, 0, 0], [0.5, 0, 0]])
    s = Springs(np.array([[0, 1]]), [1.0], [10.0], [0.0])
    K = dense(s.jacobian(x, np.zeros_like(x)), 2)
    assert np.linalg.eigvalsh(K).min() >= -1e-12
    exact = _fd(s, x, np.zeros_like(x), "x")
    assert np.linalg.eigvalsh(exact).min() < -1.0  # the exact one is indefinite
