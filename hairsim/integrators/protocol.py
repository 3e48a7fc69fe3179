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
  and collisions (Selle's second half step). ``stats`` (N_STATS,) accumulates solver
  iterations, the largest final relative residual, the solves that hit their cap, Newton
  iterations and the substeps the energy check added (``N_STATS`` slots).

``halvings(integ)`` (optional, registered with ``register``) is how many times a substep
may be halved by the energy check (0, the default: never). ``run_frame`` is the only
substep loop in hairsim.

The energy check (for linearised implicit steps, whose frozen directions can create
energy at large steps): where every force is conservative or dissipative and no
collider moves (``Flags.energy_known``), a substep whose kinetic plus potential energy
ends above its start plus the work of the scripted particles (by the trapezoid rule, give
or take half of it) is undone and taken as two half steps, recursively, at most
``halvings`` levels deep; after a clean pair the loop steps back up a level: adaptive
step halving with energy as the error indicator. The decisions depend only on the state
(serial energy sums), so results stay bit-identical at any thread count. A rejected
attempt's solver work still counts in ``stats``.
"""

from __future__ import annotations

import numpy as np
from numba.extending import overload

from .._jit import OVERLOAD_OPTIONS, Dispatch, njit
from .. import collide, selfcollide
from ..control import apply_scripts
from ..forces.protocol import each_accumulate, each_energy
from ..strain_limit import limit_strain

STEP = Dispatch("step")
FINISH = Dispatch("finish")
HALVINGS = Dispatch("halvings")

#: stats slots: CG iterations, the largest final relative residual, capped solves, Newton
#: iterations, substeps added by the energy check's halving; self-collision's passes of
#: continuous detection that found collisions, impact-zone passes, and substeps whose
#: impact zones gave up (``selfcollide.resolve``)
ITERATIONS, RESIDUAL, CAPPED, NEWTON, EXTRA, CCD, ZONES, GAVE_UP = 0, 1, 2, 3, 4, 5, 6, 7
N_STATS = 8
ROUNDING = 64.0 * 2.220446049250313e-16  # energy changes below this times the energy's size are noise
SCRIPT_SLACK = 0.5  # of the scripted particles' work (trapezoid rule): measured need on a lifted stiff chain


def register(cls, step, finish=None, halvings=None) -> None:
    STEP.register(cls, step)
    if finish is not None:
        FINISH.register(cls, finish)
    if halvings is not None:
        HALVINGS.register(cls, halvings)


def step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    """Advance x, v over one substep of length h from time t (njit verb)."""


def finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    """Complete the substep after collisions, at its end time t (njit verb)."""


@overload(step, inline="always", jit_options=OVERLOAD_OPTIONS)
def _step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    fn = STEP.find(integ)
    if fn is None:
        raise TypeError(f"{integ} is not a registered integrator")

    def impl(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
        fn(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)

    return impl


@overload(finish, inline="always", jit_options=OVERLOAD_OPTIONS)
def _finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    fn = FINISH.find(integ)
    if fn is None:
        def none(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
            pass

        return none

    def impl(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
        fn(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)

    return impl


def has_finish(integ):
    """Whether the integrator has a ``finish`` stage (njit verb: the implicit ones)."""


@overload(has_finish, inline="always", jit_options=OVERLOAD_OPTIONS)
def _has_finish(integ):
    known = FINISH.find(integ) is not None

    def impl(integ):
        return known

    return impl


def halvings(integ):
    """How many times the energy check may halve a substep (njit verb; 0 by default)."""


@overload(halvings, inline="always", jit_options=OVERLOAD_OPTIONS)
def _halvings(integ):
    fn = HALVINGS.find(integ)
    if fn is None:
        def none(integ):
            return 0

        return none

    def impl(integ):
        return fn(integ)

    return impl


@njit
def _energy(forces, x, v, m, inv_mass, t):
    """(kinetic + potential energy [J], the sum of their magnitudes: the rounding scale)."""
    kinetic = 0.0
    for i in range(x.shape[0]):
        if inv_mass[i] > 0.0:
            kinetic += 0.5 * m[i] * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1] + v[i, 2] * v[i, 2])
    potential = each_energy(forces, x, m, t)
    return kinetic + potential, kinetic + abs(potential)


@njit
def _controlled_forces(forces, x, v, m, inv_mass, t, f):
    """f = the forces on the controlled particles (inv_mass 0) at (x, v, t)."""
    f[:] = 0.0
    each_accumulate(forces, x, v, m, t, f)


@njit
def _controlled_work(x0, x1, f0, f1, inv_mass):
    """The work the scripted particles do on the rest over a substep: -f . dx on each,
    by the trapezoid rule (f the force the system exerts on it)."""
    w = 0.0
    for i in range(x0.shape[0]):
        if inv_mass[i] == 0.0:
            for c in range(3):
                w -= 0.5 * (f0[i, c] + f1[i, c]) * (x1[i, c] - x0[i, c])
    return w


@njit
def run_frame(model, integ, work, x, v, m, inv_mass, t0, h, nsub, stats):
    """``nsub`` substeps of length h from t0: scripted particles follow their tracks, the
    integrator steps, then strain limits, scripts, collisions and self-collision close each
    substep (self-collision last: it sees every other change to the motion, so that no
    intersection is created). Under an explicit integrator (no ``finish`` stage),
    self-collision filters the motion of each block of substeps (``every`` of them, at most
    ``self_contact.interval`` long, and the frame's last) as one; under an implicit one,
    each piece of a substep before its ``finish`` and inside its energy check."""
    forces, colliders, blocks, flags = model.forces, model.colliders, model.blocks, model.flags
    scripts, lim, self_contact = model.scripts, model.limits, model.self_contact
    contact_stats = stats[CCD:GAVE_UP + 1]
    contact_lists = selfcollide.no_lists()  # rebuilt at each frame's start: resumed runs match
    # self-collision acts on blocks of substeps at most self_contact.interval long
    in_blocks = flags.has_self_contact and not has_finish(integ)
    every = max(1, int(self_contact.interval / h * (1.0 + 1e-12))) if in_blocks else 1
    x_block = np.empty((x.shape[0] if in_blocks else 0, 3))
    block = 0
    x_prev = np.empty_like(x)
    depth = halvings(integ) if flags.energy_known else 0
    n_save = x.shape[0] if depth > 0 else 0
    x_save, v_save = np.empty((n_save, 3)), np.empty((n_save, 3))
    f_save, f_end = np.empty((n_save, 3)), np.empty((n_save, 3))
    if flags.has_scripts:
        apply_scripts(scripts, x, v, t0)
    if in_blocks:
        x_block[:] = x
    pieces = 1 << depth
    for k in range(nsub):
        t = t0 + k * h
        at, level = 0, 0  # position in the substep in units of h / 2^depth, and halving level
        while at < pieces:
            span = pieces >> level
            tau, dt = t + h * at / pieces, h * span / pieces
            e0, scale = 0.0, 0.0
            if depth > 0:
                x_save[:] = x
                v_save[:] = v
                e0, scale = _energy(forces, x, v, m, inv_mass, tau)
                if flags.has_scripts:
                    _controlled_forces(forces, x, v, m, inv_mass, tau, f_save)
            if flags.has_colliders:
                colliders.col_h[0] = dt  # contact friction caps by the substep length
            if flags.has_colliders or (flags.has_self_contact and not in_blocks):
                x_prev[:] = x  # the segment each particle travels, for collision detection
            step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, tau, dt, stats)
            if flags.has_strain_limit:
                limit_strain(x, v, inv_mass, lim.first, lim.second, lim.rest, lim.limit, (tau + dt) - tau)
            if flags.has_scripts:
                apply_scripts(scripts, x, v, tau + dt)
            if flags.has_colliders:
                collide.collide(colliders, x_prev, x, v, inv_mass, tau, tau + dt)
            if flags.has_self_contact and not in_blocks:
                contact_lists = selfcollide.resolve(self_contact, contact_lists, x_prev, x, v, inv_mass, dt,
                                                    contact_stats)
            finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, tau + dt, dt, stats)
            if depth > 0:
                # potentials at tau, so that explicitly time-dependent ones (gusts) count as work
                e1, scale1 = _energy(forces, x, v, m, inv_mass, tau)
                work_in = 0.0
                if flags.has_scripts:
                    _controlled_forces(forces, x, v, m, inv_mass, tau + dt, f_end)
                    work_in = _controlled_work(x_save, x, f_save, f_end, inv_mass)
                # the scripted work is known to its quadrature's accuracy: allow half of it
                if e1 > e0 + work_in + ROUNDING * (scale + scale1) + SCRIPT_SLACK * abs(work_in) and level < depth:
                    x[:] = x_save  # the step made energy: take it again as two halves
                    v[:] = v_save
                    level += 1
                    stats[EXTRA] += 1.0  # one more piece
                    continue
            at += span
            if level > 0 and at % (2 * span) == 0:
                level -= 1  # both halves done: the next piece may be twice as long
        block += 1
        if in_blocks and (block == every or k == nsub - 1):
            # the block's motion from x_block is filtered as one (Bridson's collision step)
            contact_lists = selfcollide.resolve(self_contact, contact_lists, x_block, x, v, inv_mass, block * h,
                                                contact_stats)
            x_block[:] = x
            block = 0
