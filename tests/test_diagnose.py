"""The blow-up check: bounds, and jumps against the previous frame that no external work
explains (issue 15: a run at 509% strain and 4,500x the last frame's kinetic energy ended
`completed`)."""

import numpy as np
import pytest

from hairsim.diagnose import check
from hairsim.errors import SimulationDiverged
from hairsim.forces import Gravity, Springs
from hairsim.state import State
from hairsim.system import System

G = 9.81


def _chain(stretch=1.0, speed=0.0):
    x = np.array([[0.0, 0, 0], [0.1 * stretch, 0, 0], [0.2 * stretch, 0, 0]])
    state = State(x, v=np.array([[0.0, 0, 0], [0, 0, speed], [0, 0, speed]]), mass=0.01)
    state.nail(0)
    springs = Springs(np.array([[0, 1], [1, 2]]), [0.1, 0.1], [100.0, 100.0], [0.0, 0.0])
    return System(state, [Gravity(np.array([0.0, 0.0, -G])), springs])


def _entry(system, strain):
    return {"kinetic": system.kinetic_energy(), "max_strain": strain}


def test_a_sane_frame_passes():
    system = _chain(1.01, 0.5)
    check(system, 5, 1e-3, None, previous={"kinetic": system.kinetic_energy() / 2, "max_strain": 0.01},
          frame_dt=1 / 30)


def test_strain_jump_stops_the_run():
    system = _chain(2.5)  # 150 % strain, was 1 %
    with pytest.raises(SimulationDiverged, match="strain jumped"):
        check(system, 5, 1e-3, None, previous={"kinetic": 0.0, "max_strain": 0.01}, frame_dt=1 / 30)


def test_kinetic_energy_jump_stops_the_run():
    system = _chain(1.0, 30.0)  # 30 m/s out of a frame that had 0.1 m/s
    slow = _chain(1.0, 0.1)
    with pytest.raises(SimulationDiverged, match="kinetic energy jumped"):
        check(system, 5, 1e-3, None, previous=_entry(slow, 0.0), frame_dt=1 / 30)


def test_falling_from_rest_is_explained():
    """A release: from rest to five frames of free fall's speed is not a jump."""
    system = _chain(1.0, G * 5 / 30)
    check(system, 5, 1e-3, None, previous={"kinetic": 0.0, "max_strain": 0.0}, frame_dt=1 / 30)
