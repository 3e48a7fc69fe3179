"""Bodies (what the mesh builders return) -> one System and its Layout."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..forces import AirDrag, AltitudeSprings, Drag, Gravity, Springs
from ..forces.fields import PARAMS_WIDTH
from ..mesh.roles import roles_of, tag
from ..state import State
from ..system import System
from .layout import Layout


@dataclass
class Assembly:
    """A System built from bodies, with the Layout of their particles."""

    system: System
    layout: Layout

    def __getattr__(self, name):
        """The particles' bookkeeping is the Layout's (``bodies``, ``n_written``,
        ``written_offsets``, ``global_index``, ``body_slice``)."""
        if name.startswith("__") or name in ("system", "layout"):
            raise AttributeError(name)
        return getattr(self.layout, name)


def _air(layout, flows):
    """One AirDrag over every body with an air-drag coefficient, in the given flows."""
    idx, c, normal, tris = [], [], [], []
    for b, body in enumerate(layout.bodies):
        if body.air_drag is None or not np.any(body.air_drag > 0):
            continue
        g = layout.global_index(b, np.arange(body.n))
        on = np.flatnonzero(body.air_drag > 0)
        idx.append(g[on])
        c.append(body.air_drag[on])
        normal.append(np.full(len(on), body.air_normal))
        if body.air_normal:
            tris.append(g[body.cells["triangle"]])
    if not idx:
        return []
    rows = np.array([f.params for f in flows]).reshape(-1, PARAMS_WIDTH)
    return [AirDrag(np.concatenate(idx), np.concatenate(c), np.concatenate(normal),
                    np.concatenate(tris) if tris else np.zeros((0, 3), np.int64), rows)]


def assemble(bodies, gravity=(0.0, 0.0, -9.81), drag: float = 0.0, extra_forces=(), colliders=(),
             flows=()) -> Assembly:
    """One System for all bodies: gravity, optional global drag [1/s], ``extra_forces``
    (force-mode fields), the air drag of every body in the drag-mode ``flows`` (wind,
    vortex), then one AltitudeSprings and one Springs over the whole scene (so the
    parallel kernels see all of them at once). Initial velocities come from each body's
    ``v0``."""
    layout = Layout(bodies)
    n = layout.n_state0
    x, mass, v = np.zeros((n, 3)), np.zeros(n), np.zeros((n, 3))
    springs, altitudes, nailed, internal = [], [], [], {}
    for b, body in enumerate(layout.bodies):
        g = layout.global_index(b, np.arange(body.n))
        x[g], mass[g] = body.x, body.mass
        if body.v0 is not None:
            v[g] = body.v0
        springs += [tag(Springs(g[s.idx], s.rest, s.ks, s.kd), roles_of(s)) for s in body.springs.values() if s.m]
        if body.altitude is not None and body.altitude.m:
            a = body.clamped_altitude()
            altitudes.append(AltitudeSprings(g[a.idx], a.kind, a.rest, a.ks, a.kd))
        nailed.append(g[body.nailed])
        for force in body.forces:
            internal.setdefault(type(force), []).append(force.reindexed(g))
    state = State(x, v, mass=mass)
    if nailed:
        state.nail(np.concatenate(nailed))
    forces = [Gravity(np.asarray(gravity, dtype=np.float64))] if np.any(gravity) else []
    if drag:
        forces.append(Drag.uniform(drag))
    forces += list(extra_forces)
    forces += _air(layout, flows)
    forces += [kind.concatenate(parts) for kind, parts in internal.items()]
    if altitudes:
        forces.append(AltitudeSprings.concatenate(altitudes))
    if springs:
        forces.append(tag(Springs.concatenate(springs), np.concatenate([roles_of(s) for s in springs])))
    system = System(state, forces, colliders)
    system.model.collision_skip = (layout.n_written, layout.n_state0)  # virtual particles pass through colliders
    return Assembly(system, layout)
