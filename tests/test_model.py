"""Model, State and Timeline carry a run through a checkpoint: saving and restoring them
mid-run continues bit for bit, and growing the model at events recompiles nothing."""

import numpy as np

from hairsim.forces import Gravity, Springs
from hairsim.state import State
from hairsim.system import System


def _chain(n=5):
    x = np.zeros((n, 3))
    x[:, 0] = np.linspace(0, 0.4, n)
    state = State(x, mass=0.05)
    state.nail(0)
    idx = np.stack([np.arange(n - 1), np.arange(1, n)], 1)
    system = System(state, [Gravity(np.array([0, 0, -9.81])), Springs.from_positions(x, idx, 200.0, 0.1)])
    system.schedule(0.05, "create", position=(0.5, 0, 0), mass=0.05)
    system.schedule(0.05, "attach", i=4, j=5, ks=100.0, kd=0.1)
    system.schedule(0.1, "drag", i=5, path=([0.1, 0.3], [(0.5, 0, 0), (0.6, 0, 0.2)]), ks=50.0, kd=0.5)
    system.schedule(0.2, "gravity", g=(0.0, 0.0, -5.0))
    system.schedule(0.25, "release", i=5)
    return system


def test_save_and_restore_mid_run_continue_bit_for_bit():
    a = _chain()
    for _ in range(7):
        a.advance(1 / 30, 1e-4, "symplectic_euler")
    saved = {k: np.copy(v) for k, v in a.save().items()}
    for _ in range(5):
        a.advance(1 / 30, 1e-4, "symplectic_euler")
    b = _chain()  # a fresh system from the same script, as a resumed run builds it
    b.restore(saved)
    assert b.state.n == 6 and b.model.n_attached == 1 and b.model.dragged() == [5]
    assert np.array_equal(b.gravity_vector, [0.0, 0.0, -5.0])
    for _ in range(5):
        b.advance(1 / 30, 1e-4, "symplectic_euler")
    assert np.array_equal(a.state.x, b.state.x) and np.array_equal(a.state.v, b.state.v)
    assert not b.model.dragged() and b.timeline.applied == 5


def test_events_grow_the_model_without_new_compilation():
    from hairsim.integrators.protocol import run_frame

    a = _chain()
    a.advance(1 / 30, 1e-4, "symplectic_euler")
    count = len(run_frame.signatures)
    for _ in range(10):
        a.advance(1 / 30, 1e-4, "symplectic_euler")
    assert len(run_frame.signatures) == count
