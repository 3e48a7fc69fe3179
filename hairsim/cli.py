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
        out = Path(args.out)
    else:
        if not args.scene:
            raise SceneError("hairsim run", "missing the SCENE file")
        out = Path(args.out) if args.out else Path("out") / Path(args.scene).stem
    if args.frames is not None and args.frames < 1:
        raise SceneError("--frames", f"must be >= 1, got {args.frames}")
    _set_threads(args.threads)
    progress = _Progress(not args.quiet and sys.stdout.isatty())
    warn = (lambda text: print(f"hairsim: warning: {text}", file=sys.stderr)) if not args.quiet else None
    try:
        result = run(args.scene, RunOptions(out, args.frames, False if args.no_render else None, args.video,
                                            args.overwrite, args.resume, progress, warn, _overrides(args),
                                            args.threads))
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


def _cmd_render(args) -> int:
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
        scene = build(scene_path, frames=1)
        video = args.video or scene.spec["output"]["video"]
        files = render_run(out, scene, scene.spec["render"], scene.spec["output"], video, write=folder.write)
    print(f"rendered {len([f for f in files if f.endswith('.png')])} frames" +
          (f" and video.{video}" if video != "none" else "") + f" in {out}")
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
    parser = argparse.ArgumentParser(prog="hairsim", description="Mass-spring hair, cloth and soft volumes.",
                                     epilog="Exit codes: 0 ok, 1 internal error, 2 bad input or unusable "
                                            "output folder, 3 diverged, 4 I/O error during the run, 130 interrupted, "
                                            "143 terminated (sweep: 1 when some runs failed).")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a TOML scene: frames, video, mesh series and summary")
    run.add_argument("scene", nargs="?", help="the scene file (omit with --resume DIR)")
    run.add_argument("--out", help="output folder (default out/<scene stem>)")
    run.add_argument("--frames", type=int, help="number of frames after frame 0 (overrides the scene)")
    run.add_argument("--no-render", action="store_true", help="write no PNG frames and no video")
    run.add_argument("--video", choices=("mp4", "gif", "none"), help="video format (overrides the scene)")
    run.add_argument("--threads", type=int, help="numba threads (results are identical at any count)")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    run.add_argument("--overwrite", action="store_true", help="replace the files of a previous run in --out")
    run.add_argument("--resume", action="store_true", help="continue the run in DIR from its last frame")
    run.add_argument("--set", action="append", metavar="PATH=VALUE",
                     help="set a scene key, e.g. simulation.dt=1e-4 or object.hair.bending_stiffness=2e-8 (repeatable)")
    run.set_defaults(func=_cmd_run)
    check = sub.add_parser("check", help="validate a scene and build every object; print counts and dt advice")
    check.add_argument("scene")
    check.add_argument("--set", action="append", metavar="PATH=VALUE", help="set a scene key (as for run)")
    check.set_defaults(func=_cmd_check)
    info = sub.add_parser("info", help="what a mesh file converts to")
    info.add_argument("mesh")
    info.set_defaults(func=_cmd_info)
    render = sub.add_parser("render", help="re-render frames and video from a saved run folder")
    render.add_argument("dir")
    render.add_argument("--video", choices=("mp4", "gif", "none"))
    render.set_defaults(func=_cmd_render)
    sw = sub.add_parser("sweep", help="run a scene over a grid or random sample of parameters on Dask",
                        description="Each run is `hairsim run SCENE --set PATH=VALUE ...` in DIR/runs/<id>/; the table "
                        "is DIR/sweep.json and DIR/sweep.csv. Runs on a LocalCluster with one single-threaded worker "
                        "per core, or on --scheduler. See docs/sweeps.md.")
    sw.add_argument("scene")
    sw.add_argument("--out", help="sweep folder (default out/<scene stem>-sweep)")
    sw.add_argument("--param", action="append", metavar="PATH=VALUES",
                    help="a swept key: PATH=v1,v2,... or PATH=LO:HI:lin|log:COUNT (repeatable; several form a grid)")
    sw.add_argument("--samples", type=int, help="draw N random runs from the ranges instead of the grid")
    sw.add_argument("--seed", type=int, default=0, help="seed of --samples (default 0)")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    where.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--gather", action="store_true",
                    help="workers send each run's files back and this process writes them (no shared filesystem)")
    sw.add_argument("--resume", action="store_true", help="finish a sweep in --out: skip runs already completed")
    sw.add_argument("--no-render", action="store_true", help="write no PNG frames and no video in the runs")
    sw.add_argument("--quiet", action="store_true", help="no progress and no summary line")
    sw.set_defaults(func=_cmd_sweep)
    from .interact import GESTURES, KEYS

    play = sub.add_parser("play", help="play a scene live, or build a mass-spring toy with the mouse",
                          formatter_class=argparse.RawDescriptionHelpFormatter,
                          description="A window that runs the simulation in real time (needs a display).\n\nMouse:\n"
                          + "\n".join(f"  {g}" for g in GESTURES)
                          + "\n  right button: rotate (not in 2-D); middle: pan; wheel: zoom\n\nKeys:\n"
                          + "\n".join(f"  {k:6s} {v}" for k, v in KEYS.items())
                          + "\n\nWithout SCENE it opens an empty 2-D canvas.")
    play.add_argument("scene", nargs="?", help="a scene file (default: an empty 2-D canvas)")
    play.add_argument("--2d", dest="two_d", action="store_true", help="keep everything in the x-z plane, camera along y")
    play.add_argument("--record", metavar="EVENTS.toml",
                      help="write the session as a scene with [[event]] tables, for hairsim run to replay")
    play.add_argument("--width", type=int, default=1000)
    play.add_argument("--height", type=int, default=700)
    play.add_argument("--frames", type=int, help="quit after this many display frames (scripted demos, tests)")
    play.add_argument("--screenshot", metavar="PNG", help="save the window to PNG when it quits")
    play.set_defaults(func=_cmd_play)
    demo = sub.add_parser("demo", help="the built-in hanging-chain demo: a per-frame table")
    demo.add_argument("--frames", type=int, default=60, help="frames to simulate at 30 fps (default 60)")
    demo.add_argument("--integrator", default="symplectic_euler", help="integrator name (default symplectic_euler)")
    demo.set_defaults(func=_cmd_demo)
    return parser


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
