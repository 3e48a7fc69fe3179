"""Size limits of a scene, checked from its spec before anything is allocated.

A scene that cannot fit is refused with its estimate in a one-line SceneError: the
particles and springs of every object (from the generator's parameters, the listed
points, or a mesh file's counts once it is read) against the machine's memory, the frames
and substeps of the run, the pixels of a frame. The byte figures are generous upper
estimates (measured: about 1 kB per particle plus spring with the implicit solvers).

``check_output`` bounds what a run would write against the free space of its folder; the
scene does not know that folder, so the runner calls it.
"""

from __future__ import annotations

import math
import numbers
import os
import shutil
from pathlib import Path

from ..errors import SceneError

MIN_DT = 1e-9  # s; smaller substeps overflow the substep count of a frame
MIN_FPS, MAX_FPS = 1e-3, 1e5  # frames per simulated second
MAX_FRAMES = 10**6  # frames after frame 0
MAX_SUBSTEPS = 10**10  # substeps of a whole run
MAX_PIXELS = 8192  # frame width and height [px] (VTK aborts on much larger windows)
MAX_SCENE_BYTES = 256 * 2**20  # a scene file; large point sets belong in mesh files
PARTICLE_BYTES = 4096  # state, integrator and solver work per particle (generous)
SPRING_BYTES = 1024  # per spring, its Jacobian blocks included (generous)
FRAME_PARTICLE_BYTES = 48  # a kept frame: position and velocity of a written particle
FILE_PARTICLE_BYTES = 80  # a .vtu frame per written particle (points, velocity, id, base64)


def memory_bytes() -> int:
    """The machine's physical memory [bytes] (16 GiB where the OS does not say)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return 16 * 2**30


def _bytes(n: float) -> str:
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def topology_size(kind: str, points: int, lines: int = 0, triangles: int = 0, tetra: int = 0) -> tuple:
    """(particles, springs) a body of ``kind`` builds from a mesh with these counts (upper
    estimates: hair adds a frame particle per segment, cloth and volumes altitude springs)."""
    if kind == "hair":
        return 2 * points + lines, 8 * lines
    if kind == "cloth":
        return points, 6 * triangles
    return points, 10 * tetra + lines


def generator_counts(args: dict) -> tuple:
    """(points, lines, triangles, tetra) of a validated ``generate`` table, as exact
    Python integers (nothing is generated)."""
    kind = args["type"]
    if kind in ("straight_strands", "helix_strands", "head"):
        strands = args["count"] if kind == "head" else len(args["roots"])
        return strands * (args["segments"] + 1), strands * args["segments"], 0, 0
    if kind == "cloth_grid":
        return args["nx"] * args["ny"], 0, 2 * (args["nx"] - 1) * (args["ny"] - 1), 0
    k = args["k"]
    return (k + 1) ** 3, 0, 0, 6 * k**3


def object_size(obj: dict):
    """(particles, springs, what) of a validated [[object]] table, or None when it comes
    from a mesh file (known once the file is read)."""
    if obj["kind"] == "particles" and obj["points"] is not None:
        return len(obj["points"]), len(obj["springs"] or []), f"{len(obj['points']):,} points"
    if obj["generate"] is not None:
        args = obj["generate"]
        particles, springs = topology_size(obj["kind"], *generator_counts(args))
        keys = [k for k in ("count", "segments", "nx", "ny", "k") if k in args]
        given = ([f"roots: {len(args['roots']):,}"] if "roots" in args else []) + [f"{k} = {args[k]:,}" for k in keys]
        return particles, springs, f"generate {args['type']} ({', '.join(given)})"
    return None


class Budget:
    """The particles and springs of a scene's objects so far, against the memory."""

    def __init__(self, memory: int | None = None):
        self.memory = memory_bytes() if memory is None else memory
        self.particles = self.springs = 0

    def add(self, where: str, particles: int, springs: int, what: str) -> None:
        self.particles += particles
        self.springs += springs
        need = self.particles * PARTICLE_BYTES + self.springs * SPRING_BYTES
        if need > self.memory:
            total = "" if (particles, springs) == (self.particles, self.springs) else \
                f" (with the objects before it {self.particles:.3g} and {self.springs:.3g})"
            raise SceneError(where, f"{what}: about {particles:.3g} particles and {springs:.3g} springs{total} "
                                    f"need about {_bytes(need)} of memory; this machine has {_bytes(self.memory)}")


def frame_count(name: str, sim: dict, frames: int | None) -> int:
    """The frames after frame 0: ``frames`` (--frames, or a resumed run's plan), else the
    scene's ``frames``, else round(duration * fps); at least 1 and at most MAX_FRAMES."""
    if frames is not None:
        if not (isinstance(frames, numbers.Integral) and not isinstance(frames, bool) and 1 <= frames <= MAX_FRAMES):
            raise SceneError("--frames", f"must be between 1 and {MAX_FRAMES:,}, got {frames!r}")
        return int(frames)
    if sim["frames"] is not None:
        return sim["frames"]
    where, duration, fps = f"{name}: [simulation]", sim["duration"], sim["fps"]
    if duration is None:
        raise SceneError(where, "give 'duration' [s] or 'frames'")
    exact = duration * fps
    if not exact > 0.5:
        raise SceneError(where, f"key 'duration' = {duration:g} s is 0 frames at fps = {fps:g}; give at least "
                                f"{1 / fps:.3g} s (one frame), or 'frames'")
    if not exact <= MAX_FRAMES:
        raise SceneError(where, f"key 'duration' = {duration:g} s is {exact:.3g} frames at fps = {fps:g}; "
                                f"at most {MAX_FRAMES:,} frames")
    return round(exact)


def check_substeps(name: str, frames: int, fps: float, dt: float) -> int:
    """The substeps of the whole run (each frame split into ceil(frame_dt / dt) equal
    substeps, as System.advance does), or SceneError beyond MAX_SUBSTEPS."""
    per_frame = max(1, math.ceil(1.0 / fps / dt * (1.0 - 1e-12)))
    total = frames * per_frame
    if total > MAX_SUBSTEPS:
        raise SceneError(f"{name}: [simulation]", f"key 'dt' = {dt:g} s: {frames:,} frames at fps = {fps:g} are "
                                                  f"{total:,} substeps; at most {MAX_SUBSTEPS:,} (raise 'dt' or "
                                                  f"shorten the run)")
    return total


def _free_space(folder: Path):
    """Free bytes of the file system that holds ``folder`` (its nearest existing parent),
    or None when it cannot be asked."""
    folder = Path(folder).absolute()
    for candidate in (folder, *folder.parents):
        if candidate.exists():
            try:
                return shutil.disk_usage(candidate).free
            except OSError:
                return None
    return None


def output_size(scene, render: bool, frames: int | None = None) -> tuple:
    """(bytes written to disk, bytes of frames kept in memory) of a run of ``scene``:
    the .vtu series (when ``mesh_series``) and, with ``render``, the PNG frames (about a
    byte per pixel) and the frames the renderer keeps."""
    out, frames = scene.spec["output"], (scene.frames if frames is None else frames) + 1
    n = scene.layout.n_written
    cells = sum(c.size for oc in scene.layout.object_cells for c in oc.values())
    disk = frames * (n * FILE_PARTICLE_BYTES + cells * 12) if out["mesh_series"] else 0
    kept = frames * n * FRAME_PARTICLE_BYTES if render else 0
    if render:
        disk += frames * out["width"] * out["height"]
    return disk, kept


def check_output(scene, folder, render: bool, frames: int | None = None) -> None:
    """SceneError naming ``folder`` when a run of ``scene`` would write more than its
    file system's free space, or keep more frames in memory than the machine has."""
    disk, kept = output_size(scene, render, frames)
    free = _free_space(folder)
    count = (scene.frames if frames is None else frames) + 1
    if free is not None and disk > free:
        raise SceneError(str(folder), f"the run would write about {_bytes(disk)} ({count:,} frames of "
                                      f"{scene.layout.n_written:,} particles); the disk has {_bytes(free)} free")
    memory = memory_bytes()
    if kept > memory:
        raise SceneError(str(folder), f"rendering keeps every frame in memory: about {_bytes(kept)}, more than "
                                      f"this machine's {_bytes(memory)} (fewer frames, or --no-render)")
