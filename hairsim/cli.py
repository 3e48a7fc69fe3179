"""The ``hairsim`` command line. The only place that turns errors into exit codes.

Exit codes: 0 success, 1 internal error (one line and the path of a log holding the
traceback), 2 bad input or an unusable output folder (one line, no traceback), 3
divergence (with the diagnosis), 4 an I/O error during the run (one line naming the
path and the OS error; earlier frames stay valid), 130 interrupted (SIGINT), 143
terminated (SIGTERM); `hairsim sweep` exits 1 when some runs failed (a diverged run is
a result: 0).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path

from .errors import HairsimError, MeshError, OutputError, SceneError, SimulationDiverged, Terminated

EXIT_OK, EXIT_SOME_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_IO, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130
EXIT_INTERNAL, EXIT_TERMINATED = 1, 143


def _err(text: str) -> None:
    print(f"hairsim: error: {' '.join(str(text).split())}", file=sys.stderr)


def _set_threads(n):
    if n is not None:
        import numba

        if not 1 <= n <= numba.config.NUMBA_NUM_THREADS:
            raise SceneError("--threads", f"must be between 1 and {numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(n)


def _kernels_cold() -> bool:
    """No kernel of this version of hairsim is in the cache yet (``hairsim._jit``)."""
    from . import _jit  # sets numba's cache folder

    folder = _jit.numba.config.CACHE_DIR
    return not any(name.endswith(".nbi") for _, _, names in os.walk(folder) for name in names)


class _Progress:
    """A rich progress bar (frame, simulated time, substeps/s, ETA) on terminals."""

    def __init__(self, enabled: bool):
        self.bar = None
        if enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self.bar = Progress(TextColumn("frame {task.completed}/{task.total}"), BarColumn(),
                                TextColumn("t = {task.fields[t]:.3f} s"), TextColumn("{task.fields[rate]} substeps/s"),
                                TimeRemainingColumn(), transient=True)
            self.task = self.bar.add_task("run", total=1, t=0.0, rate="-")
            self.bar.start()

    def __call__(self, frame, frames, t, rate):
        if self.bar:
            self.bar.update(self.task, completed=frame, total=frames, t=t, rate=f"{rate:,.0f}")

    def close(self):
        if self.bar:
            self.bar.stop()


def _cmd_run(args) -> int:
    from .pipeline import run_and_render as run
    from .runner import RunOptions

    if args.resume:
        if args.scene and args.out is None:
            args.out = args.scene
            args.scene = None
        if args.out is None:
            raise SceneError("--resume", "give the run folder: hairsim run --resume DIR")
        if args.scene or args.set or args.frames is not None:
            raise SceneError("--resume", "continues the run as it started; a SCENE, --set or --frames cannot "
                                         "change it (start a new run with --overwrite instead)")
        out = Path(args.out)
    else:
        if not args.scene:
            raise SceneError("hairsim run", "missing the SCENE file")
        out = Path(args.out) if args.out else Path("out") / Path(args.scene).stem
    if args.frames is not None and args.frames < 1:
        raise SceneError("--frames", f"must be >= 1, got {args.frames}")
    _set_threads(args.threads)
    if not args.quiet and _kernels_cold():
        print("hairsim: compiling kernels, first run only (a few minutes; later runs start in seconds)",
              file=sys.stderr, flush=True)
    progress = _Progress(not args.quiet and sys.stdout.isatty())
    warn = (lambda text: print(f"hairsim: warning: {text}", file=sys.stderr)) if not args.quiet else None
    try:
        result = run(args.scene, RunOptions(out, args.frames, False if args.no_render else None, args.video,
                                            args.overwrite, args.resume, progress, warn, _overrides(args),
                                            args.threads, report=True))
    finally:
        progress.close()
    if result.status == "io_error":
        _err(f"{result.error} ({result.frames_written} frames before it are complete in {out})")
        return EXIT_IO
    if result.status == "failed":
        raise result.error
    if result.status == "diverged":
        print(f"hairsim: {result.error}\nFrames written so far are valid; see {out / 'summary.json'}.",
              file=sys.stderr)
        return EXIT_DIVERGED
    if result.status == "interrupted":
        print(f"hairsim: {'terminated' if isinstance(result.error, Terminated) else 'interrupted'}; "
              f"{result.frames_written} frames are complete in {out} (continue with: hairsim run --resume {out})",
              file=sys.stderr)
        return EXIT_TERMINATED if isinstance(result.error, Terminated) else EXIT_INTERRUPTED
    if not args.quiet:
        s = result.summary
        print(f"{result.frames_written} frames, {s['totals']['substeps']:,} substeps in "
              f"{s['totals']['sim_wall_s']:.2f} s of simulation -> {out}")
    return EXIT_OK


def _overrides(args) -> tuple:
    from .scene.overrides import parse_assignment

    return tuple(parse_assignment(text) for text in (getattr(args, "set", None) or []))


def _cmd_check(args) -> int:
    import numpy as np

    from .integrators import IMPLICIT
    from .scene import build
    from .stability import estimate_dt

    scene = build(args.scene, overrides=_overrides(args))
    system = scene.system
    print(f"scene {args.scene}: {scene.frames + 1} frames at {scene.fps:g} fps, dt = {scene.dt:g} s, "
          f"integrator {scene.integrator}")
    for body in scene.layout.bodies:
        counts = ", ".join(f"{v:,} {k}" for k, v in body.counts().items() if v)
        print(f"  {body.kind} '{body.name}': {counts}; mass {body.mass.sum():.4g} kg")
    for note in [n for b in scene.layout.bodies for n in b.notes]:
        print(f"  note: {note}")
    springs = sum(f.m for f in system.forces if hasattr(f, "m"))
    n = system.state.n
    mem = n * (2 * 24 + 16 + 24) + springs * (16 + 24 + 24 + 16)
    stable = estimate_dt(system, scene.integrator, safety=1.0)
    print(f"  total: {n:,} particles ({scene.layout.n_written:,} written), {springs:,} springs, "
          f"{len(scene.colliders)} colliders, ~{mem / 1e6:.1f} MB of state")
    if np.isfinite(stable):
        verdict = "ok" if scene.dt <= stable else "TOO LARGE: the run will diverge"
        print(f"  stable dt estimate for {scene.integrator}: {stable:.3g} s (dt = {scene.dt:g} s: {verdict})")
    elif scene.integrator not in IMPLICIT:
        print(f"  stable dt estimate for {scene.integrator}: no stiffness or damping bounds the step")
    return EXIT_OK


def _cmd_info(args) -> int:
    from .mesh import build_cloth, build_hair, build_volume, load

    top = load(args.mesh)
    c = top.counts()
    print(f"{args.mesh}: {c['points']:,} points, {c['lines']:,} segments, {c['triangles']:,} triangles, "
          f"{c['tetra']:,} tetrahedra" + (f", {c['extra_points']:,} added points" if c["extra_points"] else ""))
    for note in top.notes:
        print(f"  note: {note}")
    for kind, builder, present in (("hair", build_hair, c["lines"]), ("cloth", build_cloth, c["triangles"]),
                                   ("volume", build_volume, c["tetra"])):
        if present:
            body = builder(top)
            print(f"  as {kind}: " + ", ".join(f"{v:,} {k}" for k, v in body.counts().items() if v))
        else:
            print(f"  as {kind}: not possible (no {'segments' if kind == 'hair' else kind + ' cells'})")
    return EXIT_OK


_SIMULATED_OUTPUT = ("mesh_series", "render", "usd", "report")  # [output] keys that only a run uses


def _cmd_render(args) -> int:
    from .journal import Journal
    from .record import list_files
    from .render import render_run
    from .rundir import RunFolder
    from .scene import build

    out = Path(args.dir)
    with RunFolder.open(out, create=False) as folder:
        try:
            summary = json.loads(folder.read("summary.json") or b"")
            scene_path = summary["scene"]
            if not isinstance(scene_path, str):
                raise TypeError
        except (ValueError, KeyError, TypeError):
            raise SceneError(str(out), "not a hairsim run folder (no readable summary.json naming its scene)") from None
        if folder.read("sim.pvd") is None:
            raise SceneError(str(out), "the run wrote no mesh series (sim.pvd) to render")
        saved = summary.get("overrides") or []
        if not isinstance(saved, list) or not all(isinstance(o, list) and len(o) == 2 for o in saved):
            raise SceneError(str(out), "summary.json's overrides are damaged (expected [[path, value], ...])")
        looks = _overrides(args)
        for path, _ in looks:
            if path.split(".")[0] not in ("render", "output") or path.split(".")[-1] in _SIMULATED_OUTPUT:
                raise SceneError("--set", f"'{path}': hairsim render sets only render.KEY or output.width, "
                                          "output.height and output.video (the rest needs a new run)")
        scene = build(scene_path, frames=1, overrides=tuple((p, v) for p, v in saved) + looks)
        folder.remove_stale_temps()
        if folder.read("journal.jsonl") is not None:  # the frames are the ones the run wrote
            Journal.read(folder).verify()
        video = args.video or scene.spec["output"]["video"]
        files = render_run(out, scene, scene.spec["render"], scene.spec["output"], video, write=folder.write)
        list_files(folder, summary, files)
    print(f"rendered {len([f for f in files if f.endswith('.png')])} frames" +
          (f" and video.{video}" if video != "none" else "") + f" in {out}")
    return EXIT_OK


def _cmd_export(args) -> int:
    from .usd import export_folder

    print(f"wrote {export_folder(Path(args.dir), args.usd)}")
    return EXIT_OK


def _cmd_report(args) -> int:
    from .report import write
    from .rundir import RunFolder

    out = Path(args.dir)
    with RunFolder.open(out, create=False) as folder:
        rel = write(folder)
    print(f"wrote {out / rel}")
    return EXIT_OK


def _cmd_demo(args) -> int:
    from .demo import run_demo

    run_demo(frames=args.frames, integrator=args.integrator)
    return EXIT_OK


def _cmd_sweep(args) -> int:
    from .sweep import SweepOptions, parse_param, sweep

    if not args.param:
        raise SceneError("hairsim sweep", "give at least one --param PATH=VALUES")
    if args.workers is not None and args.workers < 1:
        raise SceneError("--workers", f"must be >= 1, got {args.workers}")
    params = [parse_param(text) for text in args.param]
    out = Path(args.out) if args.out else Path("out") / f"{Path(args.scene).stem}-sweep"
    bar = None
    if not args.quiet and sys.stdout.isatty():
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        bar = Progress(TextColumn("runs"), MofNCompleteColumn(), BarColumn(), TextColumn("{task.fields[rate]}"),
                       TimeRemainingColumn(), transient=True)
        task = bar.add_task("sweep", total=1, rate="")
        start = [None]
    info = (lambda text: print(f"hairsim: {text}", file=sys.stderr)) if not args.quiet else None

    def progress(done, total, row):
        if bar is None:
            if not args.quiet:
                print(f"run {row['id']}: {row['status']} ({done}/{total})", flush=True)
            return
        start[0] = start[0] or time.perf_counter() - 1e-9
        rate = done / (time.perf_counter() - start[0]) * 60
        bar.update(task, completed=done, total=total, rate=f"{rate:.1f} runs/min")

    if bar:
        bar.start()
    try:
        doc = sweep(args.scene, SweepOptions(out, params, args.samples, args.seed, args.workers, args.scheduler,
                                             args.gather, args.resume, False if args.no_render else None,
                                             progress, info))
    finally:
        if bar:
            bar.stop()
    counts = {}
    for row in doc["runs"]:
        counts[row["status"]] = counts.get(row["status"], 0) + 1
    if not args.quiet:
        print(f"{len(doc['runs'])} runs: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items()))
              + f" -> {out / 'sweep.json'}, {out / 'sweep.csv'}")
    return EXIT_SOME_FAILED if counts.get("failed") else EXIT_OK


def _cmd_play(args) -> int:
    from .interact import Session

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise SceneError("hairsim play", "needs a display (DISPLAY is not set); on a headless machine run it "
                                         "under xvfb-run, or use hairsim run for off-screen frames")
    session = Session(args.scene, two_d=args.two_d)
    from .render.live import Viewer

    viewer = Viewer(session, args.width, args.height)
    try:
        viewer.run(args.frames)
        if args.screenshot:
            viewer.screenshot(args.screenshot)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
        if args.record:
            path = session.save(args.record)
            print(f"hairsim: {len(session.events)} events over {session.frames} frames -> {path} "
                  f"(replay: hairsim run {path})")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    from .parser import build_parser as build

    return build({"run": _cmd_run, "check": _cmd_check, "info": _cmd_info, "render": _cmd_render,
                  "sweep": _cmd_sweep, "play": _cmd_play, "demo": _cmd_demo, "export": _cmd_export,
                  "report": _cmd_report})


def _unraisable(hook) -> None:
    """An exception in a finaliser gets one line, not a traceback; an OS error there (a
    video encoder flushing onto the full disk whose error was just reported) none."""
    if not isinstance(hook.exc_value, OSError):
        _err(f"ignored while cleaning up: {type(hook.exc_value).__name__}: {hook.exc_value}")


def _terminate(signum, frame):
    raise Terminated()


def _internal_error(exc: BaseException, args) -> int:
    """One line, and the traceback in a log: ``DIR/hairsim-error.log`` in the run folder
    when there is one, else in the temporary folder."""
    import tempfile
    import traceback

    out = getattr(args, "out", None) or getattr(args, "dir", None)
    logs = [Path(out) / "hairsim-error.log"] if out and Path(out).is_dir() and not Path(out).is_symlink() else []
    logs.append(Path(tempfile.gettempdir()) / f"hairsim-error-{os.getpid()}-{int(time.time())}.log")
    for log in logs:
        try:
            with os.fdopen(os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o666), "w") as fh:
                fh.write("".join(traceback.format_exception(type(exc), exc, exc.__traceback__)))
            break
        except OSError:
            log = None
    _err(f"internal error: {type(exc).__name__}: {exc}" + (f" (traceback in {log})" if log else ""))
    return EXIT_INTERNAL


def main(argv=None) -> int:
    args = None
    try:
        try:
            signal.signal(signal.SIGTERM, _terminate)
            signal.signal(signal.SIGINT, signal.default_int_handler)
        except ValueError:  # not the main thread: signals are not ours to handle
            pass
        sys.unraisablehook = _unraisable
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (MeshError, SceneError, ValueError) as exc:
        _err(exc)
        return EXIT_BAD_INPUT
    except SimulationDiverged as exc:
        print(f"hairsim: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except OutputError as exc:
        _err(exc)
        return EXIT_IO
    except HairsimError as exc:
        _err(exc)
        return EXIT_BAD_INPUT
    except Terminated:
        print("hairsim: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("hairsim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit:
        raise
    except Exception as exc:  # a bug: one line for the user, the traceback in a log
        return _internal_error(exc, args)


if __name__ == "__main__":
    sys.exit(main())
