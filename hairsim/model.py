"""The Model: everything a run holds fixed between events (Newton/Warp's Model, against the
State that changes every substep).

It holds the force objects, the colliders, the scripted tracks and the strain limits, plus
the two forces Witkin's operations grow during a run: attached springs (Attach) and mouse
springs (Drag). ``pack(n)`` turns it into one NamedTuple of arrays for the njit loops
(cached until something changes); ``save``/``restore`` carry what events changed through
a checkpoint.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import collide, selfcollide
from ._jit import njit
from .control import Scripts, ScriptsPacked
from .forces import Gravity, MouseSprings, PythonForces, Springs, is_builtin
from .forces.protocol import each_accumulate
from .keyframes import check_times
from .linalg.blocks import KINDS, Blocks, allocate


class Limits(NamedTuple):
    first: np.ndarray  # (p,) int64 strain-limited springs
    second: np.ndarray
    rest: np.ndarray  # (p,) [m]
    limit: np.ndarray  # (p,) largest allowed strain


class Flags(NamedTuple):
    has_colliders: bool
    has_scripts: bool
    has_strain_limit: bool
    velocity_dependent: bool  # some force depends on v (velocity Verlet re-evaluates)
    fuse: int  # index of the force that can fuse symplectic Euler's update, or -1
    fuse_uses_f: bool  # with fuse: some other force (not a uniform acceleration) adds into f
    energy_known: bool  # no force or collider does work from outside (the energy check applies)
    has_self_contact: bool  # some object collides with itself and the others (``selfcollide``)


class ModelPacked(NamedTuple):
    """The Model as the njit loops see it. The substep loop unpacks it once per frame and
    passes on only the parts a step needs: binding the whole tuple inside the loop
    reference-counts all of its arrays every substep (measured: 1.1 us per substep of a
    32-particle strand)."""

    forces: tuple  # packed forces, in evaluation order
    blocks: Blocks  # Jacobian element rows of every force
    colliders: collide.ColliderModel
    scripts: ScriptsPacked
    limits: Limits
    self_contact: selfcollide.SelfContactPacked
    flags: Flags


_NO_LIMITS = Limits(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))


class Model:
    """Forces, colliders, scripts and strain limits of one System.

    Attributes
    ----------
    forces : list
        Force objects, evaluated in order; built-in ones run in njit, any other object
        with ``accumulate(x, v, t, f)`` and ``energy(x, t)`` through Python.
    colliders : list
        ``collide.Plane``, ``Sphere`` and ``Capsule``.
    scripts : control.Scripts
        Keyframed and rigid tracks of scripted particles.
    strain_limits : tuple of 4 arrays or None
        (first, second, rest, limit) of strain-limited springs.
    """

    def __init__(self, forces=(), colliders=()):
        self.forces = list(forces)
        self.colliders = list(colliders)
        self.scripts = Scripts()
        self.strain_limits = None
        self.collision_skip = (0, 0)  # particles lo <= i < hi do not collide (virtual ones)
        self.self_contact = []  # (triangles, segments, thickness, friction) per self-colliding object
        self._self_rest = np.zeros((0, 3))
        self.self_contact_interval = 0.0  # [s] self-collision filters blocks of substeps this long (0: each)
        self._attached = []  # (i, j, rest, ks, kd)
        self._mouse = {}  # particle -> (ks, kd, times, targets)
        self._packed, self._packed_n = None, -1

    def changed(self) -> None:
        """Call after editing ``forces``, ``colliders`` or a force's arrays."""
        self._packed = None

    # -- what Witkin's operations change ----------------------------------------------------
    def attach(self, i: int, j: int, ks: float, kd: float, rest: float) -> int:
        if i == j:
            raise ValueError("attach needs two different particles")
        if not (ks >= 0 and kd >= 0 and rest >= 0):
            raise ValueError("attach needs ks, kd and rest >= 0")
        self._attached.append((int(i), int(j), float(rest), float(ks), float(kd)))
        self.changed()
        return len(self._attached) - 1

    def drag(self, i: int, times, targets, ks: float, kd: float) -> None:
        t = check_times(times, "drag target")
        targets = np.asarray(targets, dtype=np.float64).reshape(len(t), 3)
        if not (ks >= 0 and kd >= 0):
            raise ValueError("drag needs ks and kd >= 0")
        self._mouse[int(i)] = (float(ks), float(kd), t, targets)
        self.changed()

    def release(self, i: int) -> None:
        if self._mouse.pop(int(i), None) is None:
            raise ValueError(f"particle {i} is not being dragged")
        self.changed()

    @property
    def n_attached(self) -> int:
        return len(self._attached)

    def dragged(self) -> list:
        return sorted(self._mouse)

    def set_gravity(self, g) -> None:
        """Set the acceleration (3,) of every Gravity force (one is added if there is none)."""
        g = np.asarray(g, dtype=np.float64).reshape(3)
        found = [f for f in self.forces if isinstance(f, Gravity)]
        if not found:
            self.forces.insert(0, Gravity(g.copy()))
        for f in found:
            f.g[:] = g
        self.changed()

    @property
    def gravity(self) -> np.ndarray:
        found = [f for f in self.forces if isinstance(f, Gravity)]
        return found[0].g.copy() if found else np.zeros(3)

    def add_strain_limit(self, springs: Springs, limit) -> None:
        """Limit the stretch of ``springs`` to ``limit`` (e.g. 0.1 = 10%) after every
        substep (Provot 1995); adds to earlier limits."""
        if not np.all(np.asarray(limit) > 0):
            raise ValueError("strain limit must be > 0")
        lim = np.broadcast_to(np.asarray(limit, dtype=np.float64), (springs.m,))
        parts = [springs.first, springs.second, springs.rest, lim]
        if self.strain_limits is not None:
            parts = [np.concatenate([a, b]) for a, b in zip(self.strain_limits, parts)]
        self.strain_limits = tuple(np.ascontiguousarray(a) for a in parts)
        self.changed()

    def add_self_contact(self, triangles, segments, thickness: float, friction: float, x_rest) -> None:
        """Let the triangles (k, 3) and segments (s, 2) of one object (global indices) collide
        with themselves and with every other such object (``selfcollide``): ``thickness`` [m],
        Coulomb ``friction``; ``x_rest`` (n, 3) the rest positions (pairs closer than the
        thickness at rest are mesh neighbours and never collide)."""
        if not (thickness > 0 and friction >= 0):
            raise ValueError("self contact needs thickness > 0 and friction >= 0")
        self.self_contact.append((np.asarray(triangles, np.int64).reshape(-1, 3),
                                  np.asarray(segments, np.int64).reshape(-1, 2), float(thickness), float(friction)))
        self._self_rest = np.array(x_rest, dtype=np.float64).reshape(-1, 3)
        self.changed()

    # -- the forces as evaluated ------------------------------------------------------------
    @property
    def attached(self) -> Springs:
        """The attached springs as one Springs (always present, maybe empty)."""
        if not self._attached:
            return Springs.empty()
        a = np.array(self._attached)
        return Springs(a[:, :2].astype(np.int64), a[:, 2], a[:, 3], a[:, 4], kernel="serial")

    @property
    def mouse(self) -> MouseSprings:
        return MouseSprings.from_targets(self._mouse)

    def evaluated(self) -> list:
        """Every force in evaluation order: the built-in ones, with the attached and mouse
        springs just before the first Springs (the order of the original single loop, so
        results did not change by a bit), then the Python ones as one group."""
        builtin = [f for f in self.forces if is_builtin(f)]
        python = [f for f in self.forces if not is_builtin(f)]
        at = next((k for k, f in enumerate(builtin) if isinstance(f, Springs)), len(builtin))
        ops = [self.attached, self.mouse]
        return builtin[:at] + ops + builtin[at:] + ([PythonForces(python)] if python else [])

    # -- packing ------------------------------------------------------------------------------
    def pack(self, n: int) -> ModelPacked:
        """The packed model for n particles (cached until ``changed`` or n changes)."""
        if self._packed is not None and self._packed_n == n:
            return self._packed
        forces = self.evaluated()
        rows = {kind: [] for kind in KINDS}
        offsets, packed = {kind: 0 for kind in KINDS}, []
        for force in forces:
            packed.append(force.pack(dict(offsets)))
            for kind, idx in force.blocks(n).items():
                rows[kind].append(np.asarray(idx, dtype=np.int64))
                offsets[kind] += len(idx)
        cat = {kind: np.concatenate(r) if r else np.zeros((0,) + ((2,) if kind == "pair" else (4,) if kind == "rank"
                                                                  else ()), np.int64) for kind, r in rows.items()}
        fusable = [k for k, f in enumerate(forces) if getattr(f, "fuses", False)]
        fuse = fusable[-1] if fusable and not self.colliders else -1
        uses_f = any(k != fuse and getattr(f, "active", True) and not getattr(f, "uniform_acceleration", False)
                     for k, f in enumerate(forces))
        limits = Limits(*self.strain_limits) if self.strain_limits is not None else _NO_LIMITS
        flags = Flags(bool(self.colliders), bool(self.scripts), self.strain_limits is not None,
                      any(getattr(f, "velocity_dependent", True) for f in forces) or bool(self.colliders), fuse, uses_f,
                      self._energy_known(forces), bool(self.self_contact))
        self._packed = ModelPacked(tuple(packed), allocate(cat["point"], cat["pair"], cat["rank"]),
                                   collide.pack(self.colliders, self.collision_skip), self.scripts.pack(), limits,
                                   selfcollide.pack(self.self_contact, self._self_rest, self.self_contact_interval), flags)
        self._packed_n = n
        self._python_group = forces[-1] if isinstance(forces[-1], PythonForces) else None  # keeps it alive
        return self._packed

    def _energy_known(self, forces) -> bool:
        """Whether the energy balance is known: every force conservative or dissipative (no
        wind, vortex or dragged target doing work) and every collider still; then kinetic
        plus potential energy can rise only by the scripted particles' work."""
        if any(getattr(f, "does_work", True) and getattr(f, "active", True) for f in forces):
            return False
        return not any(len(getattr(c, "times", ())) for c in self.colliders)

    # -- checkpoints ----------------------------------------------------------------------------
    def save(self) -> dict:
        """What events changed (attached and mouse springs, gravity), as arrays."""
        mouse = sorted(self._mouse.items())
        return {"at": np.array(self._attached, dtype=np.float64).reshape(-1, 5),
                "ms_particle": np.array([i for i, _ in mouse], dtype=np.int64),
                "ms_par": np.array([[m[0], m[1]] for _, m in mouse]).reshape(-1, 2),
                "ms_ptr": np.concatenate([[0], np.cumsum([len(m[2]) for _, m in mouse])]).astype(np.int64),
                "ms_t": np.concatenate([m[2] for _, m in mouse]) if mouse else np.zeros(0),
                "ms_x": np.concatenate([m[3] for _, m in mouse]).reshape(-1, 3) if mouse else np.zeros((0, 3)),
                "gravity": self.gravity}

    def restore(self, saved) -> None:
        self._attached = [(int(i), int(j), rest, ks, kd) for i, j, rest, ks, kd in np.asarray(saved["at"])]
        ptr = saved["ms_ptr"]
        self._mouse = {}
        for q, i in enumerate(saved["ms_particle"]):
            ks, kd = saved["ms_par"][q]
            self._mouse[int(i)] = (float(ks), float(kd), np.array(saved["ms_t"][ptr[q]:ptr[q + 1]]),
                                   np.array(saved["ms_x"][ptr[q]:ptr[q + 1]]))
        if not np.array_equal(saved["gravity"], self.gravity):
            self.set_gravity(saved["gravity"])  # a gravity event applied before the checkpoint
        self.changed()


# -- the force evaluation every integrator uses --------------------------------------------
@njit(inline="always")
def total_force(forces, colliders, flags, x, v, m, inv_mass, t, f):
    """Clear f, let every force add its share (Witkin's derivative loop), then let the
    colliders cancel the inward force of resting particles (which needs the total)."""
    f[:] = 0.0
    each_accumulate(forces, x, v, m, t, f)
    if flags.has_colliders:
        collide.contact_forces(colliders, x, v, inv_mass, t, f)
