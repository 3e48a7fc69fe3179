"""The scene runner: build a scene, advance it frame by frame, write the output layout
of ``hairsim.output`` into a locked run folder (``hairsim.rundir``) with one commit
point per frame (``hairsim.journal``), diagnose blow-ups, and resume from checkpoints
bit for bit. Rendering is a later stage (``hairsim.pipeline``); the runner keeps the
frames in memory for it when asked."""

from __future__ import annotations

import json
import platform
import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np

from . import __version__, diagnose
from . import scene as scene_mod
from .errors import OutputError, SceneError, SimulationDiverged
from .integrators.protocol import CCD, EXTRA, GAVE_UP, ZONES
from . import record
from .journal import JOURNAL, Journal
from .output import json_bytes
from .record import CHECKPOINT, Writer
from .rundir import RunFolder
from .scene.limits import check_output
from .stability import estimate_dt
from .threads import ThreadPolicy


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
    threads: int | None = None  # recorded with the run, so that --resume keeps it
    report: bool = False  # the pipeline's report stage, as [output] report says (hairsim run; sweeps: off)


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
    usd: bool = False  # the run asked for DIR/sim.usdc ([output] usd) and completed (hairsim.usd)
    report: bool = False  # DIR/report.html is due (opts.report, [output] report, completed or diverged)


def _build(scene_path, opts: RunOptions, header: dict | None):
    overrides = tuple(opts.overrides)
    if header is None:
        return scene_mod.build(scene_path, frames=opts.frames, overrides=overrides)
    scene = scene_mod.build(scene_path, frames=header["frames_planned"], overrides=overrides)
    if header["scene_sha256"] != scene.sha256:
        raise SceneError(str(scene_path), "the scene file changed since the run started; cannot resume")
    return scene


def _resume_options(header: dict, opts: RunOptions) -> None:
    """The original run's overrides and flags (--no-render, --video, --threads), unless
    given again."""
    ok = (isinstance(header.get("scene"), str) and isinstance(header.get("scene_sha256"), str)
          and isinstance(header.get("frames_planned"), int) and isinstance(header.get("overrides", []), list))
    if not ok:
        raise SceneError(str(opts.out), "the journal's header is damaged; cannot resume (start again with --overwrite)")
    opts.overrides = tuple((p, v) for p, v in header.get("overrides", []))
    flags = header.get("flags") or {}
    opts.render = flags.get("render") if opts.render is None else opts.render
    opts.video = flags.get("video") if opts.video is None else opts.video
    if opts.threads is None and isinstance(flags.get("threads"), int):
        opts.threads = max(1, min(flags["threads"], numba.config.NUMBA_NUM_THREADS))
        numba.set_num_threads(opts.threads)


def _stable_step(scene, integrator, opts: RunOptions, warnings: list) -> float:
    stable = estimate_dt(scene.system, scene.integrator, safety=1.0) if integrator.explicit else np.inf
    if np.isfinite(stable) and scene.dt > stable:
        text = (f"dt = {scene.dt:g} s is above the estimated stable step {stable:.3g} s of {scene.integrator}; "
                f"the run will probably diverge (use dt <= {0.9 * stable:.3g} s)")
        warnings.append(text)
        if opts.warn:
            opts.warn(text)
    return stable


def _header(scene_path, scene, stable, warnings, opts: RunOptions) -> dict:
    system = scene.system
    return {"scene": str(Path(scene_path).resolve()), "scene_sha256": scene.sha256, "hairsim": __version__,
            "numba": numba.__version__, "numpy": np.__version__,
            "python": platform.python_version(), "integrator": scene.integrator, "dt": scene.dt,
            "fps": scene.fps, "frames_planned": scene.frames,
            "stable_dt_estimate": float(stable) if np.isfinite(stable) else None, "particles": int(system.state.n),
            "written_particles": int(scene.layout.n_written), "warnings": warnings,
            "overrides": [[p, v] for p, v in opts.overrides],
            "flags": {"render": opts.render, "video": opts.video, "threads": opts.threads}}


@contextmanager
def _commit_atomically(deliver: bool = True):
    """Hold SIGINT and SIGTERM back while a frame commits, so that an interrupt lands
    between frames, never between a frame's journal line and its bookkeeping; without
    ``deliver`` (the last summary of a run that is ending anyway) they are dropped. Off
    the main thread (a Dask worker) signals cannot be handled, and nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught, old = [], {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if caught and deliver:
            handler = old[caught[0]]
            if callable(handler):
                handler(caught[0], None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(caught[0])


def _simulate(scene, integrator, writer: Writer, start, stable, opts):
    """Frames start+1 .. frames; returns (status, error)."""
    system = scene.system
    frame_dt = 1.0 / scene.fps
    threads = ThreadPolicy(opts.threads)
    try:
        for k in range(start + 1, scene.frames + 1):
            t0 = time.perf_counter()
            substeps = system.advance(frame_dt, scene.dt, integrator)
            wall = time.perf_counter() - t0
            strain = diagnose.max_strain(system)
            diagnose.check(system, k, scene.dt, stable if np.isfinite(stable) else None, strain,
                           previous=writer.journal.rows[-1], frame_dt=frame_dt)
            entry = _frame_entry(system, substeps, wall, strain)
            if not integrator.explicit:
                cg, residual, capped, newton, extra = system.stats[:EXTRA + 1]
                entry.update(cg_iterations=int(cg), solver_iterations=int(cg), newton_iterations=int(newton),
                             solver_residual=float(residual), capped_solves=int(capped), extra_substeps=int(extra))
            if system.model.self_contact:
                ccd, zones, gave_up = system.stats[CCD], system.stats[ZONES], system.stats[GAVE_UP]
                entry.update(ccd_passes=int(ccd), zone_passes=int(zones), zones_gave_up=int(gave_up))
            with _commit_atomically():
                writer.commit(k, entry)
                writer.refresh(force=False)
            threads.update()
            if opts.progress:
                opts.progress(k, scene.frames, system.t, substeps / wall if wall > 0 else 0.0)
    except SimulationDiverged as exc:
        writer.diagnosis = str(exc)
        return "diverged", exc
    except KeyboardInterrupt as exc:
        return "interrupted", exc
    return "completed", None


def _open(scene_path, opts: RunOptions):
    """(folder, journal or None, scene, saved checkpoint or None, scene path): the locked
    folder of a fresh run (prepared) or of a resumed one (its journal verified and cut
    back to the checkpoint; a run killed before its first checkpoint starts again from
    frame 0 with its own options). A bad scene is refused before the folder is touched;
    a folder that cannot be used is refused (SceneError) before anything runs."""
    out = Path(opts.out)
    if not opts.resume:
        scene = _build(scene_path, opts, None)
        check_output(scene, out, bool(scene.spec["output"]["render"] if opts.render is None else opts.render))
        folder = RunFolder.open(out, create=True)
        with _refusing(folder):
            record.prepare(folder, opts.overwrite)
        return folder, None, scene, None, scene_path
    folder = RunFolder.open(out, create=False)
    with _refusing(folder):
        journal = Journal.read(folder)
        _resume_options(journal.header, opts)
        scene = _build(journal.header["scene"], opts, journal.header)
        _check_header(journal.header, scene, str(out))
        folder.remove_stale_temps()
        saved = record.resume_point(folder, journal, scene.spec["output"]["mesh_series"])
        if saved is None:  # nothing to continue from: the same run from the start
            record.prepare(folder, overwrite=True)
            return folder, None, scene, None, journal.header["scene"]
    return folder, journal, scene, saved, journal.header["scene"]


@contextmanager
def _refusing(folder: RunFolder):
    """Release the folder on any failure; an I/O error before the run is a refusal."""
    try:
        yield
    except OutputError as exc:
        folder.close()
        raise SceneError(exc.path, exc.reason) from None
    except BaseException:
        folder.close()
        raise


def _check_header(header: dict, scene, where: str) -> None:
    """The journal's header says what the rebuilt scene says, in the types the runner wrote."""
    flags = header.get("flags") or {}
    same = (header.get("dt") == scene.dt and header.get("fps") == scene.fps
            and header.get("integrator") == scene.integrator and isinstance(header.get("warnings", []), list)
            and all(isinstance(w, str) for w in header.get("warnings", [])) and isinstance(flags, dict)
            and flags.get("render") in (None, True, False) and flags.get("video") in (None, "mp4", "gif", "none")
            and (flags.get("threads") is None or (type(flags["threads"]) is int and flags["threads"] >= 1)))
    if not same:
        raise SceneError(where, "the journal's header does not match the run's scene; the folder was modified "
                                "(start again with --overwrite)")


def run(scene_path, opts: RunOptions) -> RunResult:
    """Simulate a scene into ``opts.out`` (or continue one there with ``opts.resume``).
    The folder stays locked until the render and USD stages end (``finish_render``) and
    the report stage with ``opts.report`` (``finish_report``), or, without them, until
    this returns."""
    folder, journal, scene, saved, scene_path = _open(scene_path, opts)
    try:
        result = _run(folder, journal, scene, scene_path, saved, opts)
    except BaseException:
        folder.close()
        raise
    result.report = opts.report and bool(scene.spec["output"]["report"]) and result.status in ("completed",
                                                                                                 "diverged")
    if not (result.render or result.usd or result.report):
        folder.close()
    return result


def _run(folder, journal, scene, scene_path, saved, opts: RunOptions) -> RunResult:
    cfg_out = scene.spec["output"]
    render_on = cfg_out["render"] if opts.render is None else opts.render
    integrator = scene.make_integrator()
    warnings = []
    if journal is None:
        stable = _stable_step(scene, integrator, opts, warnings)
        journal = Journal.start(folder, _header(scene_path, scene, stable, warnings, opts))
    else:
        warnings = list(journal.header.get("warnings", []))
        stable = journal.header.get("stable_dt_estimate") or np.inf
    writer = Writer(folder, journal, scene, cfg_out["mesh_series"],
                    keep=bool(render_on or cfg_out["usd"]) and saved is None)
    try:
        if saved is None:
            with _commit_atomically():
                writer.commit(0, _frame_entry(scene.system, 0, 0.0))
            start = 0
        else:
            _restore(scene, saved, folder)
            start = int(saved["frame"])
            writer.extra.update({CHECKPOINT, JOURNAL})
        writer.refresh()
        status, error = _simulate(scene, integrator, writer, start, stable, opts)
    except OutputError as exc:
        status, error = "io_error", exc
        writer.diagnosis = str(exc)
    except KeyboardInterrupt as exc:
        status, error = "interrupted", exc
    writer.status = status if status != "completed" else "rendering" if render_on else "completed"
    summary, error, status = _last_refresh(writer, error, status)
    return RunResult(status, Path(opts.out), len(summary["frames"]), summary, error, warnings, scene,
                     bool(render_on) and status == "completed", opts.video or cfg_out["video"],
                     writer.frames if writer.keep else None, writer, bool(cfg_out["usd"]) and status == "completed")


def _restore(scene, saved: dict, folder: RunFolder) -> None:
    try:
        scene.system.restore(saved)
    except (KeyError, ValueError, TypeError, IndexError):  # arrays of another scene, or missing ones
        raise SceneError(str(folder.path / CHECKPOINT), "the checkpoint does not fit the run's scene; cannot "
                                                        "resume (start again with --overwrite)") from None


def _last_refresh(writer: Writer, error, status):
    """Write the final summary; if even that fails, the run is an I/O error."""
    try:
        with _commit_atomically(deliver=False):
            return writer.refresh(), error, status
    except OutputError as exc:
        writer.status, writer.diagnosis = "io_error", str(exc)
        with _commit_atomically(deliver=False):
            _mark_in_place(writer.folder, "io_error", str(exc))
        return writer.summary(), (error if status == "io_error" else exc), "io_error"


def _mark_in_place(folder: RunFolder, status: str, diagnosis: str) -> None:
    """A full disk has no room for a temporary copy: set the status of the summary on
    disk in place (a few bytes more than its blocks hold already), or leave it as it
    was; the journal holds every frame either way and --resume rebuilds the summary."""
    try:
        old = folder.read("summary.json")
        marked = {**json.loads(old), "status": status, "diagnosis": diagnosis}
    except (OutputError, ValueError, TypeError):
        return
    try:
        folder.overwrite("summary.json", json_bytes(marked))
    except OutputError:
        try:
            folder.overwrite("summary.json", old)
        except OutputError:
            pass


def finish_render(result: RunResult, files, wall_s: float | None, status: str = "completed", error=None) -> None:
    """Record the rendering (and USD) stage's files, render time [s] (None: no rendering)
    and status in the run's summary, and release the run folder."""
    writer = result.writer
    try:
        writer.extra.update(files)
        writer.render_wall_s = wall_s
        writer.status = result.status = status
        if error is not None:
            writer.diagnosis = str(error)
        result.summary, result.error, result.status = _last_refresh(writer, error or result.error, status)
    finally:
        if not (result.report and status == "completed"):  # else the report stage releases it
            writer.folder.close()


def finish_report(result: RunResult, files, status: str, error=None) -> None:
    """Record the report stage's file (and, if it was interrupted or failed, that) in the
    run's summary, and release the run folder."""
    writer = result.writer
    try:
        writer.extra.update(files)
        if status != result.status:
            writer.status = status
            writer.diagnosis = str(error) if error is not None else writer.diagnosis
        result.summary, result.error, result.status = _last_refresh(writer, error or result.error, status)
    finally:
        writer.folder.close()


def _frame_entry(system, substeps, wall, strain=None):
    s = system.state
    speed = np.linalg.norm(s.v, axis=1)
    return {"t": float(s.t), "kinetic": system.kinetic_energy(), "potential": float(system.potential_energy()),
            "max_speed": float(speed.max()) if len(speed) else 0.0,
            "max_strain": float(diagnose.max_strain(system) if strain is None else strain),
            "strains": diagnose.strains(system),
            "substeps": int(substeps), "cg_iterations": None, "solver_iterations": None, "newton_iterations": None,
            "solver_residual": None, "capped_solves": None, "wall_s": float(wall)}
