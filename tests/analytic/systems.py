"""Exactly solvable systems used across the test suite."""

from __future__ import annotations

import numpy as np

from hairsim.forces import Drag, Gravity, Springs
from hairsim.state import State
from hairsim.system import System


def oscillator(ks=100.0, m=1.0, rest=1.0, amplitude=0.1, kd=0.0):
    """Particle 1 on a spring to nailed particle 0, released at rest from rest+amplitude.

    Exact (kd = 0): x(t) = rest + amplitude cos(w t), w = sqrt(ks/m).
    """
    state = State([[0.0, 0.0, 0.0], [rest + amplitude, 0.0, 0.0]], mass=m)
    state.nail(0)
    return System(state, [Springs(np.array([[0, 1]]), [rest], [ks], [kd])])


def oscillator_exact(t, ks=100.0, m=1.0, rest=1.0, amplitude=0.1):
    return rest + amplitude * np.cos(np.sqrt(ks / m) * t)


def falling(m=2.0, g=(0.0, 0.0, -9.81), drag=0.0):
    """One particle of mass m falling under g with f = -drag v (drag [N s/m]: Drag's rate
    drag / m)."""
    state = State([[0.0, 0.0, 0.0]], mass=m)
    forces = [Gravity(np.array(g))]
    if drag:
        forces.append(Drag.uniform(drag / m, 1))
    return System(state, forces)


def run(system, integrator, t_end, dt, frame_dt=None):
    """Advance to t_end in frames of frame_dt (default: one frame)."""
    frame_dt = t_end if frame_dt is None else frame_dt
    nframes = int(round(t_end / frame_dt))
    for _ in range(nframes):
        system.advance(frame_dt, dt, integrator)
    return system
