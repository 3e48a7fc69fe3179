"""`hairsim play` in a real window, under Xvfb (.ci/run installs xvfb when it is missing)."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`

ROOT = Path(__file__).resolve().parents[1]
XVFB = shutil.which("xvfb-run")
needs_x = pytest.mark.skipif(XVFB is None, reason="xvfb-run not installed (apt-get install xvfb)")


def _under_x(*cmd, timeout=300):
    """Run under a fresh Xvfb; xvfb-run -a can lose a race for a display number with a
    server that is still exiting, so a failed start is retried."""
    import time

    env = {k: v for k, v in os.environ.items() if k not in ("VTK_DEFAULT_OPENGL_WINDOW", "DISPLAY")}
    for attempt in range(3):
        r = subprocess.run([XVFB, "-a", "-s", "-screen 0 1024x768x24", *map(str, cmd)], capture_output=True,
                           text=True, timeout=timeout, cwd=ROOT, env=env)
        if r.returncode == 0 or "Xvfb failed to start" not in r.stderr and "Can't open display" not in r.stderr:
            return r
        time.sleep(1.0 + attempt)
    return r


@needs_x
def test_window_takes_synthetic_mouse_events_and_renders(tmp_path):
    png = tmp_path / "play.png"
    r = _under_x(sys.executable, ROOT / "tests" / "play_probe.py", ROOT / "scenes" / "hanging_chain.toml", png)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["created"] == 1  # the click on empty space created a particle
    assert out["dragged"] is not None and out["actions"][-1] == "release" and out["actions"].count("drag") >= 2
    assert out["paused"]  # the space key went through the interactor too
    assert out["shape"] == [480, 640, 3] and out["image_std"] > 5 and out["distinct_colours"] > 50  # not blank
    assert png.stat().st_size > 1000


@needs_x
def test_play_records_a_session_that_hairsim_run_replays(tmp_path):
    rec, png = tmp_path / "events.toml", tmp_path / "shot.png"
    r = _under_x(sys.executable, "-m", "hairsim", "play", ROOT / "scenes" / "hanging_chain.toml", "--frames", "20",
                 "--record", rec, "--screenshot", png, "--width", "320", "--height", "240")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "events" in r.stdout and png.stat().st_size > 500
    data = tomllib.loads(rec.read_text())  # the scene, as long as the session ran
    assert 1 <= data["simulation"]["frames"] <= 20 and data["object"][0]["name"] == "chain"
    run = subprocess.run([sys.executable, "-m", "hairsim", "run", rec, "--out", tmp_path / "replay", "--no-render",
                          "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr


def test_play_without_a_display_is_a_clear_error(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "hairsim", "play"], capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 2 and "xvfb-run" in r.stderr and "Traceback" not in r.stderr


def test_play_help_lists_the_gestures_and_keys():
    r = subprocess.run([sys.executable, "-m", "hairsim", "play", "--help"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0
    for word in ("create a particle", "attach a spring", "drag it", "nail or unnail", "space", "gravity", "quit"):
        assert word in r.stdout
    assert np.all([k in r.stdout for k in ("--2d", "--record")])
