"""Self-collision (issue 16): what it costs, and what it buys.

* Cloth fold: the issue's 1 m, 40 x 40, 0.15 kg/m^2 cloth (thickness 5 mm) collapsing onto
  the floor from 75 degrees (tests/contact/test_contact_scenes.py), symplectic Euler at
  dt = 1e-4, 60 frames at 60 fps, with and without self-collision: seconds per frame
  (the ratio is the cost), and the largest count of edge-triangle intersections in any
  frame (tests/contact/geometry.py, NumPy).
* The sample drape: scenes/cloth_drape.toml (64 x 64) for its first ``--drape-frames``
  frames, the same two ways.

    python bench/self_collision.py [--no-write] [--drape-frames N]
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402
from hairsim.scene import build  # noqa: E402
from tests.contact.geometry import edge_triangle_intersections  # noqa: E402
from tests.contact.test_contact_scenes import FPS, _cloth_fold, _triangles  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _run(scene, frames, fps):
    """(seconds per frame after the first, the most intersections in a frame, CCD passes,
    impact-zone passes)."""
    system, tris = scene.system, _triangles(scene)
    system.advance(1 / fps, scene.dt, scene.integrator)  # compiles
    worst, ccd, zones = edge_triangle_intersections(system.state.x, tris), 0, 0
    wall = 0.0
    for _ in range(frames - 1):
        t = time.perf_counter()
        system.advance(1 / fps, scene.dt, scene.integrator)
        wall += time.perf_counter() - t
        worst = max(worst, edge_triangle_intersections(system.state.x, tris))
        ccd, zones = ccd + int(system.stats[5]), zones + int(system.stats[6])
    return wall / (frames - 1), worst, ccd, zones


def _drape(self_collision, frames):
    spec = tomllib.loads((ROOT / "scenes" / "cloth_drape.toml").read_text())
    spec["simulation"].pop("duration", None)
    spec["simulation"]["frames"] = frames
    spec["object"][0]["self_collision"] = self_collision
    return build(spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--drape-frames", type=int, default=30)
    args = ap.parse_args(argv)
    rows = []
    for label, make, frames, fps in (
            ("cloth fold 40 x 40, symplectic Euler dt 1e-4", lambda on: _cloth_fold(on), 60, FPS),
            (f"cloth_drape.toml 64 x 64, first {args.drape_frames} frames",
             lambda on: _drape(on, args.drape_frames), args.drape_frames, 30.0)):
        base = _run(make(False), frames, fps)
        on = _run(make(True), frames, fps)
        row = [label, f"{base[0]:.2f}", f"{on[0]:.2f}", f"{on[0] / base[0]:.2f}", str(base[1]), str(on[1]),
               str(on[2]), str(on[3])]
        print(row, flush=True)
        rows.append(row)
    body = "\n\n".join([
        "## Self-collision: cost and intersections (issue 16)",
        f"Machine: {machine()}. Command: `python bench/self_collision.py`.",
        "Seconds per frame without and with `self_collision` (the ratio is its cost; target at most 2), the "
        "most edge-triangle intersections between non-adjacent elements in any frame (target 0 with it), and "
        "the passes of continuous detection and of impact zones it needed.",
        markdown_table(["scene", "s/frame without", "s/frame with", "ratio", "intersections without",
                        "intersections with", "CCD passes", "zone passes"], rows)])
    publish("self_collision", body, not args.no_write)


if __name__ == "__main__":
    main()
