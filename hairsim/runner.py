"""The scene runner: build a scene, advance it frame by frame, write the output layout
of ``hairsim.output``, diagnose blow-ups, and resume from checkpoints bit for bit.
Rendering is a later stage (``hairsim.pipeline``); the runner keeps the frames in memory
for it when asked."""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from . import __version__, diagnose, output
from . import scene as scene_mod
from .errors import SceneError, SimulationDiverged
from .stability import estimate_dt


@dataclass
class RunOptions:
    out: Path
    frames: int | None = None
    render: bool | None = None
    video: str | None = None
    overwrite: bool = False
    resume: bool = False
    progress: object = None  # callable(frame, frames, t, substeps_per_s) or None
    warn: object = None  # callable(text) for pre-run warnings
    overrides: tuple = ()  # ((path, value), ...): scene keys set on top of the file (hairsim run --set)


@dataclass
class RunResult:
    status: str
    out: Path
    frames_written: int
    summary: dict
    error: Exception | None = None
    warnings: list = field(default_factory=list)
    scene: object = None  # the built Scene
    render: bool = False  # the run asked for rendering (frames in ``frames``, or on disk)
    video: str = "none"
    frames: list = None  # output.Frame of every frame, when kept in memory for the renderer
    writer: object = None  # the run's Writer (what the render stage adds its files to)


class Writer:
    """Writes one run's files and keeps the list of them for the summary."""

    def __init__(self, out: Path, scene, enabled: bool, keep: bool):
        self.out, self.scene, self.enabled, self.keep = out, scene, enabled, keep
        self.files = set()
        self.pvd = []
        self.frames = []  # in-memory frames for the renderer (when rendering is on)

    def write(self, rel: str, data: bytes):
        output.atomic_write(self.out / rel, data)
        self.files.add(rel)

    def cells(self):
        return self.scene.output_cells()

    def save_summary(self, summary: dict) -> None:
        summary["files"] = sorted(self.files)
        frames = summary["frames"]
        summary["totals"] = {"frames": len(frames), "substeps": sum(f["substeps"] for f in frames),
                             "sim_wall_s": sum(f["wall_s"] for f in frames)}
        output.atomic_write(self.out / "summary.json", output.json_bytes(summary))

    def frame(self, k: int, t: float):
        if not (self.enabled or self.keep):
            return
        sc = self.scene
        idx = sc.output_indices()
        s = sc.system.state
        cells = self.cells()
        if self.keep:
            self.frames.append(output.Frame(t, s.x[idx].copy(), s.v[idx].copy(), dict(cells)))
        if not self.enabled:
            return
        rel = f"mesh/{output.frame_name(k, 'vtu')}"
        self.write(rel, output.vtu_bytes(s.x[idx], s.v[idx], sc.object_ids(), cells))
        self.pvd = [e for e in self.pvd if e[1] != rel] + [(t, rel)]
        self.write("sim.pvd", output.pvd_bytes(self.pvd))


def _prepare_dir(out: Path, opts: RunOptions):
    if opts.resume:
        if not (out / "summary.json").exists() or not (out / "checkpoint.npz").exists():
            raise SceneError(str(out), "nothing to resume: no summary.json and checkpoint.npz from a previous run")
        return
    if out.exists() and any(out.iterdir()):
        if not opts.overwrite:
            raise SceneError(str(out), "output folder exists and is not empty; use --overwrite (removes only the "
                                       "files of the previous hairsim run) or --resume, or choose --out")
        summary = out / "summary.json"
        if summary.exists():
            try:
                files = json.loads(summary.read_text()).get("files", [])
            except (OSError, ValueError):
                files = []
            for rel in files + ["summary.json", "checkpoint.npz"]:
                p = (out / rel).resolve()
                if out.resolve() in p.parents and p.is_file():
                    p.unlink()
            for sub in ("mesh", "frames"):
                d = out / sub
                if d.is_dir() and not any(d.iterdir()):
                    d.rmdir()
    out.mkdir(parents=True, exist_ok=True)


def _checkpoint(scene, frame: int) -> bytes:
    return output.npz_bytes(frame=frame, **scene.system.save())


def _restore(scene, ck) -> int:
    scene.system.restore(ck)
    return int(ck["frame"])


def _load_previous(out: Path, opts: RunOptions):
    """The previous run's summary and scene path, for --resume (its overrides are kept)."""
    try:
        previous = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        raise SceneError(str(out), "nothing to resume: no readable summary.json") from None
    opts.overrides = tuple((p, v) for p, v in previous.get("overrides", []))
    return previous, previous["scene"]


def _build(scene_path, opts: RunOptions, previous):
    overrides = tuple(opts.overrides)
    scene = scene_mod.build(scene_path, frames=opts.frames, overrides=overrides)
    if previous is not None:
        if previous.get("scene_sha256") != scene.sha256:
            raise SceneError(str(scene_path), "the scene file changed since the run started; cannot resume")
        scene = scene_mod.build(scene_path, frames=previous["frames_planned"], overrides=overrides)
    return scene


def _stable_step(scene, integrator, opts: RunOptions, warnings: list) -> float:
    stable = estimate_dt(scene.system, scene.integrator, safety=1.0) if integrator.explicit else np.inf
    if np.isfinite(stable) and scene.dt > stable:
        text = (f"dt = {scene.dt:g} s is above the estimated stable step {stable:.3g} s of {scene.integrator}; "
                f"the run will probably diverge (use dt <= {0.9 * stable:.3g} s)")
        warnings.append(text)
        if opts.warn:
            opts.warn(text)
    return stable


def _new_summary(scene_path, scene, stable, warnings, overrides) -> dict:
    system = scene.system
    return {"scene": str(Path(scene_path).resolve()), "scene_sha256": scene.sha256, "hairsim": __version__,
            "numba": numba.__version__, "numpy": np.__version__, "integrator": scene.integrator, "dt": scene.dt,
            "fps": scene.fps, "frames_planned": scene.frames,
            "stable_dt_estimate": float(stable) if np.isfinite(stable) else None, "particles": int(system.state.n),
            "written_particles": int(scene.layout.n_written), "frames": [], "status": "running",
            "warnings": warnings, "overrides": [[p, v] for p, v in overrides]}


def _simulate(scene, integrator, writer, summary, start, stable, opts):
    """Frames start+1 .. frames; returns (status, error)."""
    system = scene.system
    frame_dt = 1.0 / scene.fps
    try:
        for k in range(start + 1, scene.frames + 1):
            t0 = time.perf_counter()
            substeps = system.advance(frame_dt, scene.dt, integrator)
            wall = time.perf_counter() - t0
            strain = diagnose.max_strain(system)
            diagnose.check(system, k, scene.dt, stable if np.isfinite(stable) else None, strain,
                           previous=summary["frames"][-1], frame_dt=frame_dt)
            entry = _frame_entry(system, substeps, wall, strain)
            if not integrator.explicit:
                cg, residual, capped, newton = system.stats
                entry.update(cg_iterations=int(cg), solver_iterations=int(cg), newton_iterations=int(newton),
                             solver_residual=float(residual), capped_solves=int(capped))
            summary["frames"].append(entry)
            writer.frame(k, system.t)
            writer.write("checkpoint.npz", _checkpoint(scene, k))
            writer.save_summary(summary)
            if opts.progress:
                opts.progress(k, scene.frames, system.t, substeps / wall if wall > 0 else 0.0)
    except SimulationDiverged as exc:
        summary["diagnosis"] = str(exc)
        return "diverged", exc
    except KeyboardInterrupt as exc:
        return "interrupted", exc
    return "completed", None


def run(scene_path, opts: RunOptions) -> RunResult:
    """Simulate a scene into ``opts.out`` (or continue one there with ``opts.resume``)."""
    out = Path(opts.out)
    previous = None
    if opts.resume:
        previous, scene_path = _load_previous(out, opts)
    scene = _build(scene_path, opts, previous)
    _prepare_dir(out, opts)
    cfg_out = scene.spec["output"]
    render_on = cfg_out["render"] if opts.render is None else opts.render
    writer = Writer(out, scene, cfg_out["mesh_series"], keep=bool(render_on) and not opts.resume)
    integrator = scene.make_integrator()
    warnings = []
    stable = _stable_step(scene, integrator, opts, warnings)
    summary = _new_summary(scene_path, scene, stable, warnings, tuple(opts.overrides))
    start = 0
    if previous is not None:
        start = _restore(scene, np.load(out / "checkpoint.npz"))
        summary["frames"] = previous["frames"][: start + 1]
        writer.files = set(previous.get("files", []))
        writer.pvd = [(f["t"], f"mesh/{output.frame_name(k, 'vtu')}") for k, f in enumerate(summary["frames"])]
    else:
        summary["frames"].append(_frame_entry(scene.system, 0, 0.0))
        writer.frame(0, scene.system.t)
        writer.write("checkpoint.npz", _checkpoint(scene, 0))
    writer.save_summary(summary)
    status, error = _simulate(scene, integrator, writer, summary, start, stable, opts)
    summary["status"] = status if status != "completed" else "rendering" if render_on else "completed"
    writer.save_summary(summary)
    return RunResult(status, out, len(summary["frames"]), summary, error, warnings, scene,
                     bool(render_on) and status == "completed", opts.video or cfg_out["video"],
                     writer.frames if writer.keep else None, writer)


def finish_render(result: RunResult, files, wall_s: float, status: str = "completed") -> None:
    """Record the rendering stage's files and time in the run's summary."""
    result.writer.files.update(files)
    result.summary["totals_render_wall_s"] = wall_s
    result.summary["status"] = result.status = status
    result.writer.save_summary(result.summary)


def _frame_entry(system, substeps, wall, strain=None):
    s = system.state
    speed = np.linalg.norm(s.v, axis=1)
    return {"t": float(s.t), "kinetic": system.kinetic_energy(), "potential": float(system.potential_energy()),
            "max_speed": float(speed.max()) if len(speed) else 0.0,
            "max_strain": float(diagnose.max_strain(system) if strain is None else strain),
            "substeps": int(substeps), "cg_iterations": None, "solver_iterations": None, "newton_iterations": None,
            "solver_residual": None, "capped_solves": None, "wall_s": float(wall)}
