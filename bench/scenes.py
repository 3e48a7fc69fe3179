"""Simulation against rendering time for each sample scene: 30 frames at 800 x 600.

    python bench/scenes.py [--frames 30] [--no-write]
    python bench/scenes.py --render-cost [--baseline REV]   # this renderer against REV's on the same frames
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402
from hairsim.runner import RunOptions, run  # noqa: E402

SCENES = Path(__file__).resolve().parents[1] / "scenes"


BASELINE = "fdddcac"  # the renderer before issue 17's look (plain lights, no AA, no floor, no shadows)


def _baseline_renderer(rev):
    """hairsim/render/__init__.py as of ``rev``, imported as a module of hairsim.render."""
    import importlib.util
    import subprocess

    root = Path(__file__).resolve().parents[1]
    src = subprocess.run(["git", "-C", str(root), "show", f"{rev}:hairsim/render/__init__.py"], check=True,
                         capture_output=True, text=True).stdout
    path = Path(tempfile.mkdtemp()) / "_baseline.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("hairsim.render._baseline", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def render_cost(scenes=("demo", "cloth_drape", "hair_on_head"), frames=12, rev=BASELINE, rounds=2):
    """ms per 800 x 600 frame (render, screenshot and PNG encoding) of ``rev``'s renderer and
    of this one, on the same saved frames, alternating so that both see the same machine load."""
    import time

    from hairsim import render
    from hairsim.scene import build

    old = _baseline_renderer(rev)
    rows = []
    for name in scenes:
        with tempfile.TemporaryDirectory() as d:
            result = run(SCENES / f"{name}.toml", RunOptions(Path(d) / "out", frames=frames, render=False))
            series = render.load_series(Path(d) / "out")
        scene = build(SCENES / f"{name}.toml", frames=1)
        cost = {"before": [], "after": []}
        for _ in range(rounds):
            for label, module in (("before", old), ("after", render)):
                t0 = time.perf_counter()
                module.render_frames(series, scene.colliders, scene.spec["render"], 800, 600,
                                     lambda k, rgb: render.png_bytes(rgb))
                cost[label].append(1000 * (time.perf_counter() - t0) / len(series))
        before, after = min(cost["before"]), min(cost["after"])
        rows.append([name, result.status, str(len(series)), f"{before:.0f}", f"{after:.0f}", f"{after / before:.2f}"])
        print(rows[-1], flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--render-cost", action="store_true", help="only compare the renderer with --baseline's")
    ap.add_argument("--baseline", default=BASELINE)
    args = ap.parse_args(argv)
    if args.render_cost:
        rows = render_cost(rev=args.baseline)
        print(markdown_table(["scene", "run", "frames", f"{args.baseline} ms/frame", "now ms/frame", "ratio"], rows))
        return
    rows = []
    for path in sorted(SCENES.glob("*.toml")):
        with tempfile.TemporaryDirectory() as d:
            run(path, RunOptions(Path(d) / "warm", frames=1, render=False))  # compile / load the kernels
            result = run(path, RunOptions(Path(d) / "out", frames=args.frames, video="mp4"))
        s = result.summary
        sim, ren = s["totals"]["sim_wall_s"], s.get("totals_render_wall_s", float("nan"))
        rows.append([path.stem, f"{s['written_particles']:,}", f"{s['totals']['substeps']:,}", f"{sim:.2f}",
                     f"{ren:.2f}", f"{1000 * ren / (args.frames + 1):.0f}", "yes" if ren <= sim else "no"])
        print(rows[-1], flush=True)
    body = "\n\n".join([
        f"## Sample scenes: simulation against rendering ({args.frames} frames, 800 x 600, MP4)",
        f"Machine: {machine()}. Command: `python bench/scenes.py`. Kernels warm (cached) before timing; "
        "rendering includes PNG encoding and the video.",
        markdown_table(["scene", "particles", "substeps", "simulation [s]", "render [s]", "render ms/frame",
                        "render <= simulation"], rows)])
    publish("scenes", body, not args.no_write)


if __name__ == "__main__":
    main()
