"""A validated spec -> a Scene (the System, its Layout and what the runner needs), in
one pass: the bodies, forces, colliders, strain limits, scripts and events are all known
before the System is made."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import collide
from ..control import Rigid
from ..errors import SceneError
from ..forces import Attractor, Springs, Vortex, Wind
from ..integrators import IMPLICIT, get
from . import limits
from .assemble import assemble
from .layout import Layout
from .objects import build_object
from .spec import read_scene


@dataclass
class Scene:
    """A built scene."""

    name: str  # the scene file, or "<scene>" for a dict
    sha256: str  # of the scene's bytes (with any overrides)
    spec: dict
    system: object
    layout: Layout
    colliders: list
    fps: float
    frames: int
    dt: float
    integrator: str

    @property
    def path(self) -> Path:
        return Path(self.name)

    def make_integrator(self):
        """A new instance of the scene's integrator, with its solver settings."""
        sim = self.spec["simulation"]
        if self.integrator == "implicit_euler":
            return get(self.integrator, tol=sim["newton_tolerance"], max_iterations=sim["cg_max_iterations"],
                       preconditioner=sim["cg_preconditioner"], newton_iterations=sim["newton_max_iterations"])
        if self.integrator in IMPLICIT:
            return get(self.integrator, tol=sim["cg_tolerance"], max_iterations=sim["cg_max_iterations"],
                       preconditioner=sim["cg_preconditioner"], halvings=sim["energy_halvings"])
        return get(self.integrator)

    def output_indices(self) -> np.ndarray:
        """State indices of the written particles, in output order."""
        return self.layout.output_indices(self.system.state.n)

    def output_cells(self) -> list:
        """[(cell type, (k, m) output indices)] of the current frame (attached springs as lines)."""
        return self.layout.cells(self.system.state.n, self.system.model.attached.idx)

    def object_ids(self) -> np.ndarray:
        return self.layout.object_ids(self.system.state.n)


def _fields(path, spec):
    fields = []
    for i, fd in enumerate(spec["field"]):
        mode = fd["mode"] or ("force" if fd["kind"] == "attractor" else "drag")
        try:
            if fd["kind"] == "wind":
                fields.append(Wind(tuple(fd["direction"]), fd["speed"], fd["gust_amplitude"], fd["gust_frequency"],
                                   fd["phase"], mode=mode, coupling=0.0))
            elif fd["kind"] == "vortex":
                fields.append(Vortex(tuple(fd["center"]), tuple(fd["axis"]), fd["strength"], fd["core"], mode=mode,
                                     coupling=0.0))
            else:
                fields.append(Attractor(tuple(fd["center"]), fd["strength"], fd["falloff"], fd["softening"],
                                        mode=mode, coupling=0.0))
        except ValueError as exc:
            raise SceneError(f"{path}: [[field]] #{i + 1}", str(exc)) from None
    return fields


def _colliders(path, spec):
    colliders = []
    for i, c in enumerate(spec["collider"]):
        where = f"{path}: [[collider]] #{i + 1}"
        common = dict(restitution=c["restitution"], friction=c["friction"], eps=c["eps"],
                      bounce_threshold=c["bounce_threshold"])
        if c["kind"] == "plane":
            colliders.append(collide.Plane(tuple(c["point"]), tuple(c["normal"]), **common))
        elif c["kind"] == "sphere":
            times, centers = (), ()
            if c["path"] is not None:
                times, centers = c["path"]["times"], c["path"]["centers"]
                if len(centers) != len(times):
                    raise SceneError(where, "path.centers must give one [x,y,z] per time")
            colliders.append(collide.Sphere(tuple(c["center"]), c["radius"], times=tuple(times),
                                            centers=tuple(map(tuple, centers)), **common))
        else:
            colliders.append(collide.Capsule(tuple(c["a"]), tuple(c["b"]), c["radius"], **common))
    return colliders


#: self-collision defaults: thickness [m] and Coulomb coefficient
THICKNESS, SELF_FRICTION = 0.005, 0.3


def _self_contact(path, spec, asm):
    """The self-collision of every object with ``self_collision = true``."""
    system, layout = asm.system, asm.layout
    system.model.self_contact_interval = float(spec["simulation"]["self_collision_dt"])
    for b, (body, obj) in enumerate(zip(layout.bodies, spec["object"])):
        where = f"{path}: [[object]] #{b + 1}"
        if not obj["self_collision"]:
            for key in ("thickness", "self_friction"):
                if obj[key] is not None:
                    raise SceneError(where, f"key '{key}' needs self_collision = true")
            continue
        if body.kind not in ("cloth", "hair"):
            raise SceneError(where, f"key 'self_collision' is for cloth and hair, not {body.kind}")
        g = layout.global_index(b, np.arange(body.n))
        tris, lines = body.cells.get("triangle", np.zeros((0, 3), np.int64)), body.cells.get("line", np.zeros((0, 2),
                                                                                                         np.int64))
        system.model.add_self_contact(g[tris], g[lines], THICKNESS if obj["thickness"] is None else obj["thickness"],
                                      SELF_FRICTION if obj["self_friction"] is None else obj["self_friction"],
                                      system.state.x)


def _limits_and_scripts(path, spec, asm):
    system, layout = asm.system, asm.layout
    _self_contact(path, spec, asm)
    for b, (body, obj) in enumerate(zip(layout.bodies, spec["object"])):
        g = layout.global_index(b, np.arange(body.n))
        if obj["strain_limit"] is not None:
            family = body.springs.get("stretch", body.springs.get("explicit"))
            system.set_strain_limit(Springs(g[family.idx], family.rest, family.ks, family.kd), obj["strain_limit"])
        m = obj["motion"]
        if m is None:
            continue
        where = f"{path}: [[object]] #{b + 1}"
        times = np.asarray(m["times"], dtype=float)
        tr = np.asarray(m["translations"] if m["translations"] is not None else np.zeros((len(times), 3)), float)
        ang = np.radians(np.asarray(m["angles"] if m["angles"] is not None else np.zeros(len(times)), float))
        if tr.shape != (len(times), 3) or ang.shape != (len(times),):
            raise SceneError(where, "motion needs one translation [x,y,z] and one angle per time")
        moving = layout.global_index(b, body.nailed)
        if len(moving) == 0:
            raise SceneError(where, "motion moves the nailed particles, but the object has none")
        try:
            system.script(Rigid(moving, times, tr, ang, tuple(m["axis"]), tuple(m["pivot"])))
        except ValueError as exc:
            raise SceneError(where, f"motion: {exc}") from None


def _scene_end(name, sim, frames: int, fps: float) -> float:
    """The end of the scene's own run [s] (a --frames run may stop before its events)."""
    try:
        own = limits.frame_count(name, sim, None)
    except SceneError:  # the scene gives no length of its own: the run's is the one
        own = frames
    return max(own, frames) / fps


def _check_names(name, objects):
    """Object names are how --set and sweeps address an object (object.NAME.key): unique."""
    seen = {}
    for i, obj in enumerate(objects):
        label = obj["name"] or obj["kind"]
        if label in seen:
            raise SceneError(f"{name}: [[object]] #{i + 1}", f"key 'name': '{label}' is already object #{seen[label]}'s "
                                                             "name; give each object its own name")
        seen[label] = i + 1


def _schedule_events(name, system, layout, events, end):
    """Schedule the [[event]] tables in the order the Timeline applies them (time, then
    file order), refusing now what would fail at its time or never happen: an event
    after the run's end [s], a particle that does not exist yet, an attach of a particle
    to itself, a release of a particle no drag holds, an unnail of one not nailed."""
    created = 0
    n_out = layout.n_written
    dragged = set()
    nailed = {int(i) for i in np.flatnonzero(system.state.inv_mass == 0.0)}
    for k, ev in sorted(enumerate(events), key=lambda e: (e[1]["time"], e[0])):
        where = f"{name}: [[event]] #{k + 1}"
        action = ev["action"]
        if ev["time"] > end:
            raise SceneError(where, f"key 'time': {ev['time']:g} s is after the run ends at {end:.6g} s; the "
                                    "event would never happen")

        def to_state(out_index, key="particle"):
            if not isinstance(out_index, int) or not (0 <= out_index < n_out + created):
                raise SceneError(where, f"key '{key}': particle {out_index!r} does not exist at t = {ev['time']} s "
                                        f"(0 .. {n_out + created - 1})")
            return out_index if out_index < n_out else layout.n_state0 + (out_index - n_out)

        if action == "gravity":
            system.schedule(ev["time"], "gravity", g=ev["gravity"])
        elif action == "create":
            system.schedule(ev["time"], "create", position=ev["position"], velocity=ev["velocity"], mass=ev["mass"])
            created += 1
        elif action == "attach":
            i, j = (to_state(p, "particles") for p in ev["particles"])
            if i == j:
                raise SceneError(where, f"key 'particles': attach needs two different particles, got {ev['particles']}")
            system.schedule(ev["time"], "attach", i=i, j=j, ks=ev["ks"], kd=ev["kd"], rest=ev["rest"])
        elif action == "drag":
            i = to_state(ev["particle"])
            if (ev["target"] is None) == (ev["path"] is None):
                raise SceneError(where, "drag needs exactly one of 'target' and 'path'")
            if ev["path"] is not None:
                times, pts = ev["path"]["times"], ev["path"]["points"]
                if len(pts) != len(times):
                    raise SceneError(where, "path.points must give one [x,y,z] per time")
                system.schedule(ev["time"], "drag", i=i, path=(times, pts), ks=ev["ks"], kd=ev["kd"])
            else:
                system.schedule(ev["time"], "drag", i=i, target=ev["target"], ks=ev["ks"], kd=ev["kd"])
            dragged.add(i)
        elif action == "release":
            i = to_state(ev["particle"])
            if i not in dragged:
                raise SceneError(where, f"key 'particle': release of particle {ev['particle']} at t = {ev['time']} s, "
                                        f"but no earlier drag event holds it")
            dragged.discard(i)
            system.schedule(ev["time"], action, i=i)
        else:
            i = to_state(ev["particle"])
            if action == "unnail" and i not in nailed:
                raise SceneError(where, f"key 'particle': unnail of particle {ev['particle']} at t = {ev['time']} s, "
                                        "but it is not nailed then")
            (nailed.add if action == "nail" else nailed.discard)(i)
            system.schedule(ev["time"], action, i=i)


def _check_camera(name, render):
    if render["camera"] != "manual":
        return
    where = f"{name}: [render]"
    for key in ("position", "focal_point"):
        if render[key] is None:
            raise SceneError(where, f"camera = \"manual\" needs key '{key}' [x, y, z] (m)")
    if render["position"] == render["focal_point"]:
        raise SceneError(where, "key 'position' must differ from 'focal_point' (the camera looks along their "
                                "difference)")


def build(source, frames: int | None = None, overrides=(), allow_empty: bool = False) -> Scene:
    """The Scene of a scene file (or a scene dict: mesh paths then relative to the current
    folder); ``allow_empty`` accepts one with no objects and no events (the empty canvas
    of `hairsim play`)."""
    spec, raw, name, base = read_scene(source, overrides, allow_empty)
    sim = spec["simulation"]
    fps = float(sim["fps"])
    frames = limits.frame_count(name, sim, frames)
    limits.check_substeps(name, frames, fps, float(sim["dt"]))
    _check_camera(name, spec["render"])
    budget = limits.Budget()
    for i, obj in enumerate(spec["object"]):  # generated and listed objects, before any is built
        size = limits.object_size(obj)
        if size is not None:
            budget.add(f"{name}: [[object]] #{i + 1}", *size)
    _check_names(name, spec["object"])
    bodies = [build_object(f"{name}: [[object]] #{i + 1}", obj, base, budget) for i, obj in enumerate(spec["object"])]
    colliders = _colliders(name, spec)
    fields = _fields(name, spec)
    asm = assemble(bodies, gravity=sim["gravity"], drag=sim["drag"],
                   extra_forces=[f for f in fields if f.mode == "force"], flows=[f for f in fields if f.mode == "drag"],
                   colliders=colliders)
    _limits_and_scripts(name, spec, asm)
    _schedule_events(name, asm.system, asm.layout, spec["event"], _scene_end(name, sim, frames, fps))
    return Scene(name, hashlib.sha256(raw).hexdigest(), spec, asm.system, asm.layout, colliders, fps, int(frames),
                 float(sim["dt"]), sim["integrator"])
