"""One [[object]] table -> a Body (hair, cloth, volume or particles), from a mesh file or a
generator, transformed, with its nailed particles and initial velocity."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import MeshError, SceneError
from ..mesh import build_cloth, build_hair, build_particles, build_volume, load, validate
from ..mesh import generators as gen
from ..mesh.material import preset
from ..mesh.topology import Topology
from . import limits
from .checks import is_index, show

MATERIAL = {"hair": ("stretch_stiffness", "bending_stiffness", "twist_stiffness", "youngs_modulus", "shear_modulus",
                     "radius", "damping", "air_drag"),
            "cloth": ("stretch_stiffness", "shear_stiffness", "poisson", "bending_stiffness", "damping", "air_drag"),
            "volume": ("youngs_modulus", "poisson", "damping"), "particles": ()}
ALL_MATERIAL = sorted(set(sum(MATERIAL.values(), ())))


def _generate(where, args) -> Topology:
    kind = args["type"]
    try:
        if kind == "straight_strands":
            return gen.straight_strands(args["roots"], args["direction"], args["length"], args["segments"])
        if kind == "helix_strands":
            return gen.helix_strands(args["roots"], args["direction"], args["length"], args["segments"],
                                     args["radius"], args["turns"])
        if kind == "head":
            pts, normals = gen.sphere_points(args["count"], args["radius"], args["center"], args["cap_angle"])
            return gen.grow_strands(pts, normals, args["length"], args["segments"], args["curl_radius"], args["turns"])
        if kind == "cloth_grid":
            return gen.cloth_grid(args["nx"], args["ny"], args["width"], args["height"])
        return gen.tet_box(args["k"], args["size"], args["origin"])
    except (ValueError, TypeError) as exc:
        raise SceneError(where, f"generate {kind}: {exc}") from None


def rotation(degrees) -> np.ndarray:
    """The matrix of rotations about x, then y, then z by ``degrees`` (3,)."""
    r = np.eye(3)
    for axis, a in enumerate(np.radians(np.asarray(degrees, dtype=float).reshape(3))):
        c, s = np.cos(a), np.sin(a)
        i, j = [(1, 2), (0, 2), (0, 1)][axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        if axis == 1:
            m[i, j], m[j, i] = s, -s
        r = m @ r
    return r


def _transform(top: Topology, table):
    if table is None:
        return top
    r, move, scale = rotation(table["rotate"]), np.asarray(table["translate"], dtype=float), table["scale"]
    top.points = (top.points * scale) @ r.T + move
    if len(top.extra_points):
        top.extra_points = (top.extra_points * scale) @ r.T + move
    return top


def _nail_indices(where, body, nail):
    if nail is None or nail == "roots":
        if nail == "roots" and body.kind != "hair":
            raise SceneError(where, "nail = \"roots\" is only for hair")
        return None  # the hair builder nails roots
    if isinstance(nail, str):
        raise SceneError(where, f"nail must be a list of indices, \"roots\" or {{ box = ... }}, got {nail!r}")
    if isinstance(nail, dict):
        box = np.asarray(nail["box"], dtype=float)
        x = body.x[: body.n_written]
        inside = np.all((x >= box.min(axis=0)) & (x <= box.max(axis=0)), axis=1)
        if not inside.any():
            raise SceneError(where, "nail.box contains no particle of the object")
        return np.flatnonzero(inside)
    if not all(is_index(i) and i < body.n_written for i in nail):
        raise SceneError(where, f"key 'nail': indices must be integers in [0, {body.n_written - 1}], got {show(nail)}")
    return np.asarray(nail, dtype=np.int64)


def _particles(where, spec):
    if spec["points"] is None:
        raise SceneError(where, "a particles object needs 'points'")
    for bad in ("mesh", "generate"):
        if spec[bad] is not None:
            raise SceneError(where, f"a particles object takes 'points', not '{bad}'")
    for key in ("transform", "material", "density", *ALL_MATERIAL):
        if spec[key] is not None:
            raise SceneError(where, f"key '{key}' does not apply to kind = \"particles\" (they take points, "
                                    f"springs, ks, kd, rest and mass)")
    n = len(spec["points"])
    if isinstance(spec["mass"], list) and len(spec["mass"]) != n:
        raise SceneError(where, f"key 'mass' must be one number or {n} values (one per point), got "
                                f"{len(spec['mass'])} values")
    for k, (i, j) in enumerate(spec["springs"] or []):
        if i >= n or j >= n or i == j:
            problem = f"joins particle {i} to itself" if i == j else f"refers to a particle beyond {n - 1}"
            raise SceneError(where, f"key 'springs': spring {k} [{i}, {j}] {problem}")
    if spec["velocities"] is not None and len(spec["velocities"]) != n:
        raise SceneError(where, f"key 'velocities' must give {n} vectors [vx, vy, vz] (one per point), got "
                                f"{len(spec['velocities'])}")
    try:
        body = build_particles(spec["points"], spec["springs"] or [], spec["ks"], spec["kd"], spec["rest"],
                               1.0 if spec["mass"] is None else spec["mass"], spec["name"] or "particles")
    except ValueError as exc:
        raise SceneError(where, str(exc)) from None
    if spec["velocities"] is not None:
        body.v0 = np.asarray(spec["velocities"], dtype=float)
    return body


def _material(where, spec):
    """The builder's material keys and the density: a preset, overridden by explicit keys."""
    kind = spec["kind"]
    extra = [k for k in ALL_MATERIAL if spec[k] is not None and k not in MATERIAL[kind]]
    if extra:
        raise SceneError(where, f"key '{extra[0]}' does not apply to {kind} (use {', '.join(MATERIAL[kind])})")
    values = {}
    if spec["material"] is not None:
        try:
            values = preset(spec["material"], kind)
        except ValueError as exc:
            raise SceneError(where, f"key 'material': {exc}") from None
    density = values.pop("density", None)
    values.update({k: spec[k] for k in MATERIAL[kind] if spec[k] is not None})
    return values, spec["density"] if spec["density"] is not None else density


def _meshed(where, spec, base: Path, budget=None):
    kind = spec["kind"]
    if (spec["mesh"] is None) == (spec["generate"] is None):
        raise SceneError(where, "give exactly one of 'mesh' and 'generate'")
    for key in ("points", "springs", "rest", "velocities"):
        if spec[key] is not None:
            raise SceneError(where, f"key '{key}' is only for kind = \"particles\"")
    try:
        top = load(base / spec["mesh"]) if spec["mesh"] is not None else validate(_generate(where, spec["generate"]))
    except MeshError as exc:
        raise SceneError(where, f"mesh {exc}") from None
    if spec["mesh"] is not None and budget is not None:  # generated objects were counted from their parameters
        size = limits.topology_size(kind, len(top.all_points), len(top.lines), len(top.triangles), len(top.tetra))
        budget.add(where, *size, f"mesh {spec['mesh']}")
    top = _transform(top, spec["transform"])
    material, density = _material(where, spec)
    mass = spec["mass"]
    if isinstance(mass, list):
        raise SceneError(where, "a list of masses is only for kind = \"particles\"")
    dens = {} if density is None or mass is not None else {"density": density}
    name = spec["name"] or kind
    try:
        if kind == "hair":
            return build_hair(top, name, mass=mass, root=spec["root"], clamp_root=spec["clamp_root"], **dens,
                              **material)
        if kind == "cloth":
            return build_cloth(top, name, mass=mass, **dens, **material)
        return build_volume(top, name, mass=mass, **dens, **material)
    except ValueError as exc:
        raise SceneError(where, str(exc)) from None
    except MeshError as exc:
        raise SceneError(where, f"mesh {exc}") from None


def build_object(where, spec, base: Path, budget=None):
    """The Body of one validated [[object]] table; a mesh file's particles and springs are
    added to ``budget`` (a ``limits.Budget``) once it is read, before they are built."""
    body = _particles(where, spec) if spec["kind"] == "particles" else _meshed(where, spec, base, budget)
    nail = _nail_indices(where, body, spec["nail"])
    if nail is not None:
        body.nailed = np.unique(np.concatenate([body.nailed, nail])).astype(np.int64)
    if spec["velocity"] is not None:
        body.v0 = np.tile(np.asarray(spec["velocity"], dtype=float), (body.n, 1))
    return body
