"""The scene file contract: every table, key, type, default and unit, in one place,
nested tables (``generate``, ``transform``, ``motion``, ``nail``, paths) and the keys each
event action needs included.

``hairsim.scene.spec`` validates against it, and docs/scenes.md is generated from it
(a test checks that the document is current).
"""

from __future__ import annotations

from ..integrators import INTEGRATORS as _REGISTRY
from ..mesh.material import PRESETS
from . import limits
from .checks import (NUMBER, at_least_2, box, colour, fraction, frame_count, frame_rate, halving_levels,
                     increasing_times, index_pairs, masses, non_negative, nonzero_vec3, number_list, pixels, positive,
                     positive_vec3, time_step, unit_interval, vec3, vec3_list)


class Key:
    """One scene key: accepted Python types, default (``REQUIRED`` if none), unit, doc, an
    optional check returning an error text or None, choices, and for a table-valued key
    the schema of its keys (``table``: a dict of Keys, or a function of the table's
    value that returns one, for ``generate`` whose keys depend on its ``type``)."""

    def __init__(self, types, default, unit, doc, check=None, choices=None, table=None):
        self.types, self.default, self.unit, self.doc = types, default, unit, doc
        self.check, self.choices, self.table = check, choices, table


REQUIRED = object()
INTEGRATORS = tuple(_REGISTRY)

SIMULATION = {
    "duration": Key(NUMBER, None, "s", "simulated time; writes round(duration * fps) + 1 frames (frame 0 is the "
                    "initial state; at least one frame). Give this or `frames`.", positive),
    "frames": Key(int, None, "", f"number of frames after frame 0 (alternative to `duration`; at most "
                  f"{limits.MAX_FRAMES:,})", frame_count),
    "fps": Key(NUMBER, 30, "1/s", f"output frames per simulated second ({limits.MIN_FPS:g} to {limits.MAX_FPS:g})",
               frame_rate),
    "dt": Key(NUMBER, 1e-4, "s", f"the substep (upper bound: each frame is split into equal substeps <= dt; at "
              f"least {limits.MIN_DT:g} s)", time_step),
    "integrator": Key(str, "symplectic_euler", "", "integrator name", choices=INTEGRATORS),
    "cg_tolerance": Key(NUMBER, 1e-4, "", "baraff_witkin and selle: relative CG residual (implicit_euler sets "
                        "its CG tolerances from `newton_tolerance`)", positive),
    "cg_max_iterations": Key(int, 200, "", "implicit solvers: CG iteration limit per solve", positive),
    "newton_tolerance": Key(NUMBER, 1e-4, "", "implicit_euler: Newton residual |h f - M dv| relative to the "
                            "step's impulse (at least its gravity impulse h g |m|)", fraction),
    "newton_max_iterations": Key(int, 20, "", "implicit_euler: Newton iterations per step at most (a step that "
                                 "does not converge counts in `capped_solves`)", positive),
    "energy_halvings": Key(int, None, "", "baraff_witkin and selle: how many times a substep that would gain "
                           "energy (kinetic plus potential rising with no external work to explain it) is redone "
                           "as two half steps; default 4, 0 turns the check off; it does not run where a wind, a "
                           "vortex, a dragged particle or a moving collider does work (reported per frame as "
                           "`extra_substeps`)", halving_levels),
    "cg_preconditioner": Key(str, "auto", "", "implicit solvers: `band` (block-banded Cholesky, exact for "
                             "hair strands), `jacobi`, or `auto` (band where it holds every coupling, else jacobi)",
                             choices=("auto", "band", "jacobi")),
    "self_collision_dt": Key(NUMBER, 0.002, "s", "objects with `self_collision`, explicit integrators: the "
                             "motion of each block of substeps at most this long is filtered as one (Bridson's "
                             "collision step; every substep when `dt` is longer; the implicit integrators filter "
                             "every substep); smaller is closer to continuous contact and costs more", positive),
    "gravity": Key(list, [0.0, 0.0, -9.81], "m/s^2", "gravitational acceleration", vec3),
    "drag": Key(NUMBER, 0.0, "1/s", "mass-proportional drag on every particle, f = -drag m v (a particle falls "
                "at g / drag); the air's drag on hair and cloth is each object's `air_drag`", non_negative),
}

TRANSFORM = {
    "translate": Key(list, [0.0, 0.0, 0.0], "m", "translation", vec3),
    "rotate": Key(list, [0.0, 0.0, 0.0], "deg", "rotations about x, then y, then z", vec3),
    "scale": Key(NUMBER, 1.0, "", "uniform scale", positive),
}

MOTION = {
    "times": Key(list, REQUIRED, "s", "keyframe times", increasing_times),
    "translations": Key(list, None, "m", "one translation [x,y,z] per time (default none)", vec3_list),
    "angles": Key(list, None, "deg", "one rotation angle per time about `axis` through `pivot` (default none)",
                  number_list),
    "axis": Key(list, [0.0, 0.0, 1.0], "", "rotation axis", nonzero_vec3),
    "pivot": Key(list, [0.0, 0.0, 0.0], "m", "rotation centre", vec3),
}

NAIL_BOX = {"box": Key(list, REQUIRED, "m", "corners [[x0,y0,z0],[x1,y1,z1]]: nails the points inside", box)}

SPHERE_PATH = {
    "times": Key(list, REQUIRED, "s", "keyframe times", increasing_times),
    "centers": Key(list, REQUIRED, "m", "one centre [x,y,z] per time", vec3_list),
}

DRAG_PATH = {
    "times": Key(list, REQUIRED, "s", "keyframe times", increasing_times),
    "points": Key(list, REQUIRED, "m", "one target [x,y,z] per time", vec3_list),
}

OBJECT = {
    "name": Key(str, None, "", "object name (default: kind and number)"),
    "kind": Key(str, REQUIRED, "", "what the object is", choices=("hair", "cloth", "volume", "particles")),
    "mesh": Key(str, None, "", "mesh file, relative to the scene file (any format meshio reads)"),
    "generate": Key(dict, None, "", "inline generator table: `type` plus its parameters (see below)",
                    table=lambda value: generator_keys(value)),
    "density": Key(NUMBER, None, "kg/m | kg/m^2 | kg/m^3", "linear (hair; kg/m^3 with `youngs_modulus` and "
                   "`radius`), areal (cloth) or volumetric (volume) density; defaults 6.63e-6 (human hair), 0.15, "
                   "1000", positive),
    "mass": Key((int, float, list), None, "kg", "total mass (instead of density); for `particles` a scalar "
                "per particle or one value per point", masses),
    "material": Key(str, None, "", "a preset: human_hair (hair); cotton, silk, denim (cloth); jelly, rubber "
                    "(volume). Explicit keys override it (values and sources: docs/materials.md)",
                    choices=tuple(PRESETS)),
    "stretch_stiffness": Key(NUMBER, None, "N | N/m", "hair: EA [N] (default 19.6, human hair); cloth: Young's "
                             "modulus x thickness [N/m] (default 2000, cotton)", positive),
    "bending_stiffness": Key(NUMBER, None, "N m^2 | N m", "hair: EI [N m^2] (default 7.84e-9); cloth: flexural "
                             "rigidity per unit width B [N m] (default 1e-5)", non_negative),
    "twist_stiffness": Key(NUMBER, None, "N m^2", "hair: GJ (default 6.03e-9)", non_negative),
    "shear_stiffness": Key(NUMBER, None, "N/m", "cloth: in-plane shear modulus x thickness (default from "
                           "`poisson`, else 3/8 stretch_stiffness; cotton 50)", non_negative),
    "youngs_modulus": Key(NUMBER, None, "Pa", "hair (with `radius`): derives EA, EI, GJ and, with `density` in "
                          "kg/m^3, the linear density; volume: E (default 2e5)", positive),
    "shear_modulus": Key(NUMBER, None, "Pa", "hair: G (default E / 2.6)", positive),
    "radius": Key(NUMBER, None, "m", "hair: fibre radius, with `youngs_modulus`", positive),
    "poisson": Key(NUMBER, None, "", "cloth: derives shear_stiffness = Y / (2 (1 + poisson)) when it is not "
                   "given; volume: Poisson's ratio nu, 0.25 (default) up to below 0.5 (each tetrahedron's volume "
                   "spring adds lambda - mu to the spring network's lambda = mu)", non_negative),
    "damping": Key(NUMBER, None, "s", "stiffness-proportional (Rayleigh) damping beta: every spring gets "
                   "kd = beta ks; defaults 1e-4 (hair), 1e-5 (cloth), 2e-3 (volume)", non_negative),
    "air_drag": Key(NUMBER, None, "N s/m^2 | N s/m^3", "drag of the air (and of `[[field]]` winds) on the "
                    "velocity relative to it: hair per unit length (default 2e-4), cloth per unit area on "
                    "the normal component (default 0.5); 0 turns it off", non_negative),
    "root": Key(str, "lowest", "", "hair: which end of each strand is the root",
                choices=("lowest", "highest", "top", "bottom")),
    "clamp_root": Key(bool, True, "", "hair: clamp each root (hold its direction, as a follicle does), not "
                      "just pin it"),
    "nail": Key((list, str, dict), None, "", "particles to nail: a list of indices (the object's own points), "
                "\"roots\" (hair) or { box = [[x0,y0,z0],[x1,y1,z1]] }", table=NAIL_BOX),
    "strain_limit": Key(NUMBER, None, "", "maximum edge stretch, e.g. 0.1 for 10% (position correction after "
                        "each substep)", positive),
    "self_collision": Key(bool, False, "", "cloth and hair: collide with itself and with every other object that "
                          "has it (vertex-triangle and edge-edge repulsion with friction, continuous detection "
                          "and impact zones after each substep, Bridson et al. 2002)"),
    "thickness": Key(NUMBER, None, "m", "with `self_collision`: the collision thickness, the cloth's or twice a "
                     "strand's collision radius (default 0.005)", positive),
    "self_friction": Key(NUMBER, None, "", "with `self_collision`: the Coulomb coefficient between contacts "
                         "(default 0.3)", non_negative),
    "transform": Key(dict, None, "", "{ translate = [x,y,z], rotate = [deg about x, y, z], scale = s } applied "
                     "to the mesh (scale, then rotate, then translate)", table=TRANSFORM),
    "velocity": Key(list, None, "m/s", "initial velocity of every particle", vec3),
    "motion": Key(dict, None, "", "scripted rigid motion of the nailed particles: { times = [...], "
                  "translations = [[x,y,z], ...], angles = [deg, ...], axis = [x,y,z], pivot = [x,y,z] }",
                  table=MOTION),
    "points": Key(list, None, "m", "particles: the points [[x,y,z], ...]", vec3_list),
    "springs": Key(list, None, "", "particles: springs [[i,j], ...] (may be empty)", index_pairs),
    "ks": Key(NUMBER, 100.0, "N/m", "particles: spring stiffness", non_negative),
    "kd": Key(NUMBER, 0.1, "N s/m", "particles: spring damping", non_negative),
    "rest": Key(list, None, "m", "particles: rest lengths (default: initial distances)", number_list),
    "velocities": Key(list, None, "m/s", "particles: one initial velocity per point", vec3_list),
}


def _strands(extra=None):
    keys = {"roots": Key(list, REQUIRED, "m", "root points [[x,y,z], ...]", vec3_list),
            "direction": Key(list, [0.0, 0.0, -1.0], "", "growth direction", nonzero_vec3),
            "length": Key(NUMBER, 0.3, "m", "strand length", positive),
            "segments": Key(int, 20, "", "segments per strand", positive)}
    return {**keys, **(extra or {})}


GENERATORS = {
    "straight_strands": _strands(),
    "helix_strands": _strands({"radius": Key(NUMBER, 0.01, "m", "helix radius", positive),
                               "turns": Key(NUMBER, 3.0, "", "turns over the length", positive)}),
    "head": {"count": Key(int, 500, "", "strands", positive),
             "radius": Key(NUMBER, 0.1, "m", "head radius", positive),
             "center": Key(list, [0.0, 0.0, 0.0], "m", "head centre", vec3),
             "cap_angle": Key(NUMBER, 75.0, "deg", "the cap's half-angle about +z",
                              lambda v: None if 0 < v <= 180 else "must be in (0, 180]"),
             "length": Key(NUMBER, 0.2, "m", "strand length", positive),
             "segments": Key(int, 20, "", "segments per strand", positive),
             "curl_radius": Key(NUMBER, 0.0, "m", "helix radius (0: straight strands)", non_negative),
             "turns": Key(NUMBER, 3.0, "", "helix turns over the length", positive)},
    "cloth_grid": {"nx": Key(int, 32, "", "points along x", at_least_2),
                   "ny": Key(int, 32, "", "points along y", at_least_2),
                   "width": Key(NUMBER, 1.0, "m", "size along x", positive),
                   "height": Key(NUMBER, 1.0, "m", "size along y", positive)},
    "tet_box": {"k": Key(int, 4, "", "cubes per side", positive),
                "size": Key(list, [1.0, 1.0, 1.0], "m", "box size", positive_vec3),
                "origin": Key(list, [0.0, 0.0, 0.0], "m", "lowest corner", vec3)},
}


def generator_keys(value) -> dict:
    """The keys of a ``generate`` table: ``type`` plus that generator's parameters."""
    kind = value.get("type") if isinstance(value, dict) else None
    return {"type": Key(str, REQUIRED, "", "generator", choices=tuple(GENERATORS)), **GENERATORS.get(kind, {})}


COLLIDER = {
    "kind": Key(str, REQUIRED, "", "collider shape", choices=("plane", "sphere", "capsule")),
    "point": Key(list, [0.0, 0.0, 0.0], "m", "plane: a point on it", vec3),
    "normal": Key(list, [0.0, 0.0, 1.0], "", "plane: its outward normal", nonzero_vec3),
    "center": Key(list, [0.0, 0.0, 0.0], "m", "sphere: centre", vec3),
    "radius": Key(NUMBER, 0.1, "m", "sphere, capsule: radius", positive),
    "a": Key(list, [0.0, 0.0, 0.0], "m", "capsule: one end of its axis", vec3),
    "b": Key(list, [0.0, 0.0, 1.0], "m", "capsule: the other end", vec3),
    "restitution": Key(NUMBER, 0.0, "", "k_r: normal velocity kept (reversed) at impact", unit_interval),
    "friction": Key(NUMBER, 0.0, "", "Coulomb friction coefficient mu", non_negative),
    "eps": Key(NUMBER, 1e-4, "m", "contact thickness", positive),
    "bounce_threshold": Key(NUMBER, 0.2, "m/s", "impacts slower than this are inelastic, so that bouncing "
                            "particles come to rest (PhysX's default)", non_negative),
    "path": Key(dict, None, "", "sphere: keyframed centre { times = [...], centers = [[x,y,z], ...] }",
                table=SPHERE_PATH),
}

# Keys an issue retired: a scene that still uses one gets this one-line error.
RETIRED = {
    "object": {
        "stretch": "'stretch' is retired: give stretch_stiffness (hair EA [N], cloth [N/m]) or youngs_modulus",
        "bend": "'bend' is retired: give bending_stiffness (hair EI [N m^2], cloth B [N m])",
        "torsion": "'torsion' is retired: give twist_stiffness (hair GJ [N m^2])",
        "altitude": "'altitude' is retired: the altitude springs follow from bending_stiffness and "
                    "twist_stiffness (hair) or youngs_modulus (volume)",
        "straight_angle": "'straight_angle' is retired: every hair segment has its frame (see docs/materials.md)",
    },
    "field": {"coupling": "'coupling' is retired: a drag-mode field acts through each object's air_drag"},
}

FIELD = {
    "kind": Key(str, REQUIRED, "", "field type", choices=("wind", "vortex", "attractor")),
    "mode": Key(str, None, "", "\"force\" (f = u on every particle) or \"drag\" (u is the air's velocity, "
                "felt through each object's `air_drag`); default drag for wind and vortex, force for attractor",
                choices=("force", "drag")),
    "direction": Key(list, [1.0, 0.0, 0.0], "", "wind direction", nonzero_vec3),
    "speed": Key(NUMBER, 1.0, "m/s", "wind speed (drag mode) or force magnitude [N] (force mode)"),
    "gust_amplitude": Key(NUMBER, 0.0, "m/s", "wind gust amplitude"),
    "gust_frequency": Key(NUMBER, 0.0, "Hz", "wind gust frequency", non_negative),
    "phase": Key(NUMBER, 0.0, "rad", "wind gust phase"),
    "center": Key(list, [0.0, 0.0, 0.0], "m", "vortex axis point or attractor centre", vec3),
    "axis": Key(list, [0.0, 0.0, 1.0], "", "vortex axis", nonzero_vec3),
    "strength": Key(NUMBER, 1.0, "", "vortex [m^2/s] or attractor strength (negative repels)"),
    "core": Key(NUMBER, 0.1, "m", "vortex core radius", positive),
    "falloff": Key(NUMBER, 2.0, "", "attractor power-law exponent", non_negative),
    "softening": Key(NUMBER, 0.05, "m", "attractor softening length", positive),
}

EVENT = {
    "time": Key(NUMBER, REQUIRED, "s", "applied at the first substep at or after this time", non_negative),
    "action": Key(str, REQUIRED, "", "what happens",
                  choices=("create", "attach", "drag", "release", "nail", "unnail", "gravity")),
    "position": Key(list, None, "m", "create: where", vec3),
    "velocity": Key(list, [0.0, 0.0, 0.0], "m/s", "create: initial velocity", vec3),
    "mass": Key(NUMBER, 1.0, "kg", "create: mass", positive),
    "particles": Key(list, None, "", "attach: [i, j] (global output indices)",
                     lambda v: index_pairs([v]) and "must be [i, j], two integers >= 0"),
    "particle": Key(int, None, "", "drag, release, nail, unnail: the particle (global output index)"),
    "ks": Key(NUMBER, 100.0, "N/m", "attach, drag: stiffness", non_negative),
    "kd": Key(NUMBER, 1.0, "N s/m", "attach, drag: damping", non_negative),
    "rest": Key(NUMBER, None, "m", "attach: rest length (default: current distance)", non_negative),
    "target": Key(list, None, "m", "drag: fixed target point", vec3),
    "path": Key(dict, None, "", "drag: moving target { times = [...], points = [[x,y,z], ...] }", table=DRAG_PATH),
    "gravity": Key(list, None, "m/s^2", "gravity: the new gravitational acceleration", vec3),
}

#: The keys each event action needs (besides time and action).
EVENT_NEEDS = {"create": ("position",), "attach": ("particles",), "drag": ("particle",), "release": ("particle",),
               "nail": ("particle",), "unnail": ("particle",), "gravity": ("gravity",)}

OUTPUT = {
    "mesh_series": Key(bool, True, "", "write DIR/mesh/frame_NNNNN.vtu and DIR/sim.pvd"),
    "render": Key(bool, True, "", "render DIR/frames/frame_NNNNN.png"),
    "video": Key(str, "mp4", "", "video of the frames", choices=("mp4", "gif", "none")),
    "usd": Key(bool, False, "", "write DIR/sim.usdc after the run: the objects (hair as linear BasisCurves, cloth "
               "and volume surfaces as Meshes, particles as Points) and colliders, one time sample per frame, for "
               "Blender, Houdini or usdview (also: hairsim export DIR)"),
    "width": Key(int, 800, "px", f"frame width (even numbers for mp4; at most {limits.MAX_PIXELS})", pixels),
    "height": Key(int, 600, "px", f"frame height (at most {limits.MAX_PIXELS})", pixels),
    "report": Key(bool, True, "", "write DIR/report.html when the run completes or diverges: one self-contained "
                  "page (no network) with the video, plots over time of energy, strain, speed, substeps and solver "
                  "iterations, the scene text and the versions (sweep runs write none; `hairsim report DIR` writes one "
                  "for any saved run)"),
}


def _color_range(v):
    ok = (len(v) == 2 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
          and v[0] < v[1])
    return None if ok else "must be [low, high], two numbers with low < high"


RENDER = {
    "camera": Key(str, "auto", "", "\"auto\" frames the whole scene over all frames; \"manual\" uses position, "
                  "focal_point and up", choices=("auto", "manual")),
    "position": Key(list, None, "m", "camera position", vec3),
    "focal_point": Key(list, None, "m", "camera focal point", vec3),
    "up": Key(list, [0.0, 0.0, 1.0], "", "camera up direction", nonzero_vec3),
    "view": Key(list, [1.0, -1.6, 0.8], "", "auto camera: direction from the scene centre to the camera",
                nonzero_vec3),
    "background": Key(str, "white", "", "background colour (a pyvista colour name or #rrggbb)", colour),
    "color_by": Key(str, "none", "", "colour particles by", choices=("none", "speed", "strain")),
    "hair_style": Key(str, "lines", "", "draw hair as", choices=("lines", "tubes")),
    "show_colliders": Key(bool, True, "", "draw planes, spheres and capsules"),
    "line_width": Key(NUMBER, 2.0, "px", "hair line width (at most 100)",
                      lambda v: None if 0 < v <= 100 else "must be in (0, 100] px"),
    "anti_aliasing": Key(str, "fxaa", "", "edge smoothing: VTK's FXAA post-pass (cheap), SSAA (2 x 2 "
                         "supersampling, about 4x the cost) or none", choices=("fxaa", "ssaa", "none")),
    "shadows": Key(bool, True, "", "the key light casts shadows (a shadow map) on the objects, colliders and floor"),
    "floor": Key(bool, True, "", "draw a plane collider as a floor: a subtle checker about the subject that fades "
                 "into the background (false: a plain grey square)"),
    "color_range": Key(list, None, "", "[low, high] of the colour map (default: 0 to the 98th percentile of the "
                       "values over all frames, one range for the run)", _color_range),
    "color_bar": Key(bool, True, "", "a colour bar at the right edge when color_by is not \"none\""),
    "fill": Key(NUMBER, 0.67, "", "auto camera: share of the picture's height or width the subject (objects over "
                "all frames, spheres, capsules) spans", lambda v: None if 0.05 <= v <= 1.0 else "must be in [0.05, 1]"),
}

TABLES = {"simulation": (SIMULATION, False), "object": (OBJECT, True), "collider": (COLLIDER, True),
          "field": (FIELD, True), "event": (EVENT, True), "output": (OUTPUT, False), "render": (RENDER, False)}


def _rows(keys: dict) -> list:
    out = ["| key | type | default | unit | meaning |", "|---|---|---|---|---|"]
    names = {int: "integer", float: "number", str: "string", bool: "boolean", list: "array", dict: "table"}
    for name, k in keys.items():
        types = k.types if isinstance(k.types, tuple) else (k.types,)
        if float in types:
            types = tuple(t for t in types if t is not int)
        tname = " or ".join(sorted({names[t] for t in types}))
        default = "required" if k.default is REQUIRED else ("" if k.default is None else f"`{k.default}`")
        doc = k.doc + (f" (one of {', '.join(f'`{c}`' for c in k.choices)})" if k.choices else "")
        out.append(f"| `{name}` | {tname} | {default} | {k.unit} | {doc} |")
    return out + [""]


NESTED = {"object.transform": TRANSFORM, "object.motion": MOTION, "object.nail (a box)": NAIL_BOX,
          "collider.path": SPHERE_PATH, "event.path": DRAG_PATH}


def markdown() -> str:
    """docs/scenes.md, generated from this schema."""
    out = ["# Scene files", "",
           "A scene is a TOML file (read with `tomllib`). Paths are relative to the scene file. An unknown key, a "
           "wrong type or an out-of-range value is an error that names the file, the table and the key. "
           "`hairsim check SCENE` validates a scene and builds every object without running it.", "",
           "This page is generated from `hairsim/scene/schema.py`: `python -c \"from hairsim.scene.schema import "
           "markdown; print(markdown(), end='')\" > docs/scenes.md`.", ""]
    for table, (keys, array) in TABLES.items():
        out += [f"## `{'[[' + table + ']]' if array else '[' + table + ']'}`", ""] + _rows(keys)
    out += ["Each event action needs: " + "; ".join(f"`{a}`: " + ", ".join(f"`{k}`" for k in needs)
                                                   for a, needs in EVENT_NEEDS.items()) + ".", ""]
    for where, keys in NESTED.items():
        out += [f"## `{where}`", ""] + _rows(keys)
    out += ["## Generators (`generate = { type = ..., ... }`)", "", "| type | parameters (defaults) |", "|---|---|"]
    for name, params in GENERATORS.items():
        ps = ", ".join(f"`{p}`" + (" (required)" if k.default is REQUIRED else f" = {k.default}")
                       for p, k in params.items())
        out.append(f"| `{name}` | {ps} |")
    out += ["", "`head` grows `count` strands along the normals of a spherical cap (a head) of `radius` about "
            "`center`, within `cap_angle` degrees of +z; `curl_radius > 0` makes them helices.", "",
            "## Integrators (`[simulation] integrator`)", "", "| name | order | kind | source |", "|---|---|---|---|"]
    for name, cls in _REGISTRY.items():
        out.append(f"| `{name}` | {cls.order} | {'explicit' if cls.explicit else 'implicit'} | {cls.source} |")
    return "\n".join(out + [""] + _limits())


def _limits() -> list:
    L = limits
    return ["## Limits", "",
            "Checked before anything is simulated or written (a refused scene exits 2 with the estimate):", "",
            f"- the scene file is a regular file of at most {L.MAX_SCENE_BYTES // 2**20} MiB, in UTF-8; numbers are "
            "finite (TOML's `nan` and `inf` are refused), integers fit in 64 bits, `true`/`false` are not numbers;",
            f"- `dt` >= {L.MIN_DT:g} s, `fps` from {L.MIN_FPS:g} to {L.MAX_FPS:g}, from 1 to {L.MAX_FRAMES:,} "
            f"frames, at most {L.MAX_SUBSTEPS:.0e} substeps in the run (frames x ceil(1 / (fps dt)));",
            f"- frames of at most {L.MAX_PIXELS} x {L.MAX_PIXELS} px;",
            "- the particles and springs of all objects, estimated from the generators' parameters, the listed "
            "points or the mesh files' counts, at about "
            f"{L.PARTICLE_BYTES} bytes per particle and {L.SPRING_BYTES} per spring, fit in the machine's memory.", ""]
