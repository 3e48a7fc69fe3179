"""What an integrator provides, and the one frame driver that runs it.

An integrator is one class with a ``name``, its ``order``, whether it is ``explicit``, its
cited ``source`` and ``amplification(h, lam, gamma)`` (its 2 x 2 step matrix on
x'' = -lam x - gamma x', which the stable-step estimate reads), plus

* ``pack()``: its parameters as a NamedTuple (a Butcher tableau, a tolerance);
* ``workspace(model, n)``: its scratch arrays as a NamedTuple, reused every frame;
* njit kernels registered with ``register(Packed, step, finish)``:
  ``step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)``
  advances x and v over one substep (the model's parts: see ``model.ModelPacked``);
  ``finish`` (optional, same arguments) runs after the substep's strain limits, scripts
  and collisions (Selle's second half step). ``stats`` (4,) accumulates solver
  iterations, the largest final relative residual, the solves that hit their cap, and Newton iterations.

``run_frame`` is the only substep loop in hairsim.
"""

from __future__ import annotations

import numpy as np
from numba.extending import overload

from .._jit import OVERLOAD_OPTIONS, Dispatch, njit
from .. import collide
from ..control import apply_scripts
from ..strain_limit import limit_strain

STEP = Dispatch("step")
FINISH = Dispatch("finish")

#: stats slots: CG iterations, the largest final relative residual, capped solves, Newton iterations
ITERATIONS, RESIDUAL, CAPPED, NEWTON = 0, 1, 2, 3


def register(cls, step, finish=None) -> None:
    STEP.register(cls, step)
    if finish is not None:
        FINISH.register(cls, finish)


def step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    """Advance x, v over one substep of length h from time t (njit verb)."""


def finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    """Complete the substep after collisions, at its end time t (njit verb)."""


@overload(step, jit_options=OVERLOAD_OPTIONS)
def _step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    fn = STEP.find(integ)
    if fn is None:
        raise TypeError(f"{integ} is not a registered integrator")

    def impl(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
        fn(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)

    return impl


@overload(finish, jit_options=OVERLOAD_OPTIONS)
def _finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    fn = FINISH.find(integ)
    if fn is None:
        def none(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
            pass

        return none

    def impl(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
        fn(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)

    return impl


@njit
def run_frame(model, integ, work, x, v, m, inv_mass, t0, h, nsub, stats):
    """``nsub`` substeps of length h from t0: scripted particles follow their tracks, the
    integrator steps, then strain limits, scripts and collisions (last, so that nothing
    ends a substep inside a collider) close each substep."""
    forces, colliders, blocks, flags = model.forces, model.colliders, model.blocks, model.flags
    scripts, lim = model.scripts, model.limits
    x_prev = np.empty_like(x)
    if flags.has_colliders:
        colliders.col_h[0] = h  # contact friction caps by the substep length
    if flags.has_scripts:
        apply_scripts(scripts, x, v, t0)
    for k in range(nsub):
        t = t0 + k * h
        if flags.has_colliders:
            x_prev[:] = x  # the segment each particle travels, for collision detection
        step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)
        if flags.has_strain_limit:
            limit_strain(x, v, inv_mass, lim.first, lim.second, lim.rest, lim.limit, (t + h) - t)
        if flags.has_scripts:
            apply_scripts(scripts, x, v, t + h)
        if flags.has_colliders:
            collide.collide(colliders, x_prev, x, v, inv_mass, t, t + h)
        finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t + h, h, stats)
