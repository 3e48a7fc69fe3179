"""The ``hairsim`` command line's arguments: every command, flag and help text (the
commands themselves are in ``hairsim.cli``, the only place that prints and exits)."""

from __future__ import annotations

import argparse


def build_parser(handlers: dict) -> argparse.ArgumentParser:
    """The argument parser; ``handlers`` maps each command name to its function (``cli``)."""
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
    run.set_defaults(func=handlers["run"])
    check = sub.add_parser("check", help="validate a scene and build every object; print counts and dt advice")
    check.add_argument("scene")
    check.add_argument("--set", action="append", metavar="PATH=VALUE", help="set a scene key (as for run)")
    check.set_defaults(func=handlers["check"])
    info = sub.add_parser("info", help="what a mesh file converts to")
    info.add_argument("mesh")
    info.set_defaults(func=handlers["info"])
    render = sub.add_parser("render", help="re-render frames and video from a saved run folder")
    render.add_argument("dir")
    render.add_argument("--video", choices=("mp4", "gif", "none"))
    render.add_argument("--set", action="append", metavar="PATH=VALUE",
                        help="another look without re-simulating: render.KEY=VALUE (e.g. render.color_by=strain), "
                             "output.width, output.height or output.video, on top of the run's own --set (repeatable)")
    render.set_defaults(func=handlers["render"])
    export = sub.add_parser("export", help="write a saved run as USD (objects and colliders, a time sample per frame)")
    export.add_argument("dir")
    export.add_argument("--usd", metavar="FILE", help="the USD file (.usdc, .usd or .usda; default DIR/sim.usdc)")
    export.set_defaults(func=handlers["export"])
    report = sub.add_parser("report", help="write DIR/report.html: video, plots over time, scene and versions in "
                                           "one self-contained page")
    report.add_argument("dir")
    report.set_defaults(func=handlers["report"])
    _add_sweep(sub, handlers)
    from .interact import GESTURES, KEYS  # noqa: E402 (the play help lists them)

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
    play.set_defaults(func=handlers["play"])
    demo = sub.add_parser("demo", help="the built-in hanging-chain demo: a per-frame table")
    demo.add_argument("--frames", type=int, default=60, help="frames to simulate at 30 fps (default 60)")
    demo.add_argument("--integrator", default="symplectic_euler", help="integrator name (default symplectic_euler)")
    demo.set_defaults(func=handlers["demo"])
    return parser


def _add_sweep(sub, handlers) -> None:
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
    sw.set_defaults(func=handlers["sweep"])
