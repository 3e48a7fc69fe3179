"""Every sample scene runs through the real CLI at a few frames, and its invariants hold."""

import json
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`

ROOT = Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))


def hairsim(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "hairsim", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def test_the_required_sample_scenes_exist():
    names = {p.stem for p in SCENES}
    assert {"hair_on_head", "cloth_drape", "flag_wind", "jelly_cube", "hanging_chain", "witkin_2d", "demo"} <= names
    for p in SCENES:
        assert p.read_text().startswith("#"), f"{p.name} must open with a comment saying what it shows"


@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_scene_runs_and_keeps_its_invariants(scene, tmp_path):
    from hairsim.collide import distances, pack
    from hairsim.scene import build

    out = tmp_path / "run"
    r = hairsim("run", scene, "--out", out, "--frames", 2, "--no-render", "--quiet")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and len(summary["frames"]) == 3
    built = build(scene, frames=2)
    col = pack(built.colliders)
    for k in range(3):
        mesh = meshio.read(out / "mesh" / f"frame_{k:05d}.vtu")
        assert np.all(np.isfinite(mesh.points)) and np.all(np.isfinite(mesh.point_data["velocity"]))
        if built.colliders:
            d = distances(col, mesh.points, summary["frames"][k]["t"])
            assert d.min() > -1e-6, f"frame {k}: a particle is inside a collider by {-d.min():.3g} m"
