"""Threads under load (issue 19): the demo scene with the machine made busy by this script.

    python bench/under_load.py [--frames 30] [--busy 2] [--repeats 3] [--no-write]

Starts ``--busy`` CPU-bound processes (a Python spin loop each), then times
``hairsim run scenes/demo.toml --frames N --no-render`` with the default threads, with
``--threads 1``, and (for the record) with the environment variants a user could set
(``OMP_WAIT_POLICY=ACTIVE`` restores libgomp's spinning, ``HAIRSIM_THREADS=fixed`` turns
the load-aware thread count off). Rounds are interleaved so that a slow spell hits all
variants alike; the figure is the simulated wall time the run reports in its summary
(the start-up and kernel loading are the same for all). Target: default threads at most
1.5x the ``--threads 1`` time under load. Also measured without the load.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET_RATIO = 1.5

VARIANTS = {
    "default threads": ([], {}),
    "--threads 1": (["--threads", "1"], {}),
    "default, fixed thread count": ([], {"HAIRSIM_THREADS": "fixed"}),
    "default, fixed, OMP_WAIT_POLICY=ACTIVE": ([], {"HAIRSIM_THREADS": "fixed", "OMP_WAIT_POLICY": "ACTIVE"}),
}


def _spin(stop):
    x = 0
    while not stop.is_set():
        for _ in range(10_000):
            x += 1


def sim_seconds(frames: int, args: list, env: dict) -> float:
    """The simulated wall time [s] of one demo run (summary totals.sim_wall_s)."""
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([sys.executable, "-m", "hairsim", "run", str(ROOT / "scenes" / "demo.toml"), "--out",
                            str(Path(d) / "o"), "--frames", str(frames), "--no-render", "--quiet", *args],
                           cwd=ROOT, capture_output=True, text=True, env={**os.environ, **env}, timeout=3600)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
        return json.loads((Path(d) / "o" / "summary.json").read_text())["totals"]["sim_wall_s"]


def measure(frames: int, repeats: int) -> dict:
    times = {name: [] for name in VARIANTS}
    for _ in range(repeats):
        for name, (args, env) in VARIANTS.items():
            times[name].append(sim_seconds(frames, args, env))
    return {name: statistics.median(t) for name, t in times.items()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--busy", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args(argv)
    sim_seconds(1, [], {})  # compile or load the kernels once
    quiet = measure(args.frames, args.repeats)
    stop = multiprocessing.Event()
    load = [multiprocessing.Process(target=_spin, args=(stop,), daemon=True) for _ in range(args.busy)]
    for p in load:
        p.start()
    try:
        loaded = measure(args.frames, args.repeats)
    finally:
        stop.set()
        for p in load:
            p.join()
    base_q, base_l = quiet["--threads 1"], loaded["--threads 1"]
    rows = [[name, f"{quiet[name]:.2f}", f"{quiet[name] / base_q:.2f}", f"{loaded[name]:.2f}",
             f"{loaded[name] / base_l:.2f}"] for name in VARIANTS]
    ratio = loaded["default threads"] / base_l
    verdict = "met" if ratio <= TARGET_RATIO else "MISSED"
    body = "\n".join([
        "## Threads under load (issue 19)", "",
        f"Demo scene (40 x 40 cotton, symplectic Euler, dt = 1e-4 s), {args.frames} frames, no rendering: "
        f"simulated wall time [s], median of {args.repeats} interleaved rounds, quiet and with {args.busy} "
        f"CPU-bound processes started by the benchmark. Ratios against `--threads 1` in the same condition.", "",
        markdown_table(["variant", "quiet [s]", "/ threads 1", f"{args.busy} busy [s]", "/ threads 1"], rows), "",
        f"**Default threads under load: {ratio:.2f}x the single-thread time (target <= {TARGET_RATIO}): {verdict}.**",
        "", f"Machine: {machine()}"])
    publish("under_load", body, write=not args.no_write)


if __name__ == "__main__":
    main()
