"""Every sample scene runs through the real CLI at a few frames, and its invariants hold; four
scenes run whole and do what their opening comments say, measured on the written meshes."""

import json
import re
import subprocess
import sys
import tomllib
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


def run_whole(name, tmp_path, timeout=900):
    """Run scenes/NAME.toml (or the scene file NAME) to its end as a user would, into
    tmp_path/STEM; the frame times and the written points (frames, particles, 3), read back
    from its mesh/*.vtu."""
    scene = Path(name) if isinstance(name, Path) else ROOT / "scenes" / f"{name}.toml"
    out = tmp_path / scene.stem
    r = hairsim("run", scene, "--out", out, "--no-render", "--threads", 1, "--quiet", timeout=timeout)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    t = np.array([f["t"] for f in summary["frames"]])
    x = np.array([meshio.read(out / "mesh" / f"frame_{k:05d}.vtu").points for k in range(len(t))])
    return t, x


def floor(name):
    """The point and unit normal of the scene's plane collider."""
    (plane,) = [c for c in tomllib.loads((ROOT / "scenes" / f"{name}.toml").read_text())["collider"]
                if c["kind"] == "plane"]
    normal = np.asarray(plane.get("normal", [0.0, 0.0, 1.0]), dtype=float)
    return np.asarray(plane.get("point", [0.0, 0.0, 0.0]), dtype=float), normal / np.linalg.norm(normal)


def turning_points(s, swing):
    """Indices of the maxima and minima of the series ``s`` where it turns, a turn counting
    once ``s`` has come back by at least ``swing`` from it (wiggles smaller than that are no
    turns); the start is no turn."""
    turns, hi, lo, heading = [], 0, 0, 0  # heading: +1 rising, -1 falling, 0 not yet known
    for k in range(1, len(s)):
        if heading >= 0 and s[k] > s[hi]:
            hi = k
        if heading <= 0 and s[k] < s[lo]:
            lo = k
        if heading >= 0 and s[hi] - s[k] >= swing:
            turns += [hi] if heading else []
            heading, lo = -1, k
        elif heading <= 0 and s[k] - s[lo] >= swing:
            turns += [lo] if heading else []
            heading, hi = 1, k
    return turns


def test_turning_points_count_turns_not_wiggles():
    t = np.linspace(0.0, 1.0, 301)
    s = np.sin(2 * np.pi * 3 * t) + 0.03 * np.sin(2 * np.pi * 40 * t)  # 3 Hz: 6 turns, and a jitter
    assert len(turning_points(s, 0.1)) == 6
    assert len(turning_points(s, 0.001)) == 18  # a swing below the jitter's counts its turns near the peaks
    assert turning_points(t, 0.01) == [] and turning_points(np.zeros(5), 0.01) == []


def test_the_flag_flaps(tmp_path):
    """flag_wind: once the wind has built up (after the first second), the free edge's
    out-of-plane position changes direction at least 4 times per simulated second. The
    position is the free edge's mean offset along the normal of the flag's initial plane; a
    change of direction counts once the edge has come back 1 cm."""
    t, x = run_whole("flag_wind", tmp_path)
    nailed = np.ptp(x, axis=0).max(axis=1) == 0.0  # the points that never move
    assert 0 < nailed.sum() < x.shape[1]
    reach = np.linalg.norm(x[0][:, None] - x[0][nailed][None], axis=2).min(axis=1)
    free = reach > reach.max() - 1e-6  # the edge farthest from the nailed one
    centre = x[0].mean(axis=0)
    normal = np.linalg.svd(x[0] - centre)[2][2]
    offset = ((x[:, free] - centre) @ normal).mean(axis=1)
    later = t >= 1.0
    changes = len(turning_points(offset[later], 0.01)) / (t[later][-1] - t[later][0])
    assert changes >= 4.0, f"the free edge changes direction {changes:.2f} times per second"


def test_the_jelly_wobbles(tmp_path):
    """jelly_cube: after impact its top oscillates through at least 3 extrema of at least 2 mm
    before settling. "Its top" is the top face of the resting cube, measured from the bottom
    face (the distance between the two faces' centres), so that a bounce or a roll of the whole
    cube is no wobble; an extremum's size is its distance from the settled value (the mean
    over the last 0.5 s), and settled means within 1 mm of it all through those 0.5 s."""
    t, x = run_whole("jelly_cube", tmp_path)
    point, up = floor("jelly_cube")
    h = (x - point) @ up  # height above the floor
    span = np.ptp(h[-1])
    top, bottom = h[-1] > h[-1].max() - 0.1 * span, h[-1] < h[-1].min() + 0.1 * span  # one layer of points each
    assert top.sum() >= 4 and bottom.sum() >= 4
    height = np.linalg.norm(x[:, top].mean(axis=1) - x[:, bottom].mean(axis=1), axis=1)
    impact = int(np.argmax(h.min(axis=1) < 1e-3))
    assert impact > 0, "the cube never reaches the floor"
    rest = height[t >= t[-1] - 0.5]
    settled = rest.mean()
    assert np.abs(rest - settled).max() < 1e-3, "the cube has not settled by the end of the scene"
    after = height[impact - 1:]  # from the frame before contact: the first squash is an extremum
    sizes = after[turning_points(after, 5e-4)] - settled
    big = sizes[np.abs(sizes) >= 2e-3]
    assert len(big) >= 3 and big.min() < 0.0 < big.max(), f"extrema after impact (mm): {np.round(sizes * 1e3, 1)}"


def test_a_soft_jelly_keeps_every_tetrahedron_the_right_way_out(tmp_path):
    """jelly_cube at a fifth of the preset's stiffness (20 kPa, nu 0.45), through its impact
    and first squash (1 s): no tetrahedron inverts, none is crushed below a quarter of its
    rest volume. The volume springs hold it (without them, 50 kPa already inverted)."""
    text = (ROOT / "scenes" / "jelly_cube.toml").read_text()
    assert text.count('material = "jelly"') == 1 and text.count("duration = 4.5") == 1
    scene = tmp_path / "jelly_cube.toml"
    scene.write_text(text.replace('material = "jelly"', 'material = "jelly"\nyoungs_modulus = 2e4')
                     .replace("duration = 4.5", "duration = 1.0"))
    t, x = run_whole(scene, tmp_path)
    tets = meshio.read(tmp_path / "jelly_cube" / "mesh" / "frame_00000.vtu").cells_dict["tetra"]
    a, b, c, d = (x[:, tets[:, k]] for k in range(4))
    volume = np.einsum("fij,fij->fi", b - a, np.cross(c - a, d - a)) / 6
    ratio = volume / volume[0]
    assert x[:, :, 2].min() < 0.01, "the cube never reaches the floor"
    assert ratio.min() > 0.25, f"a tetrahedron is crushed to {ratio.min():.3f} of its volume (frame " \
                               f"{np.unravel_index(ratio.argmin(), ratio.shape)[0]})"


def test_the_demo_drapes_onto_the_floor(tmp_path):
    """demo: at least 15% of the cloth's vertices end within 1 cm of the floor."""
    t, x = run_whole("demo", tmp_path)
    point, up = floor("demo")
    near = np.mean((x[-1] - point) @ up <= 0.01)
    assert near >= 0.15, f"{near:.1%} of the vertices end within 1 cm of the floor"


def test_the_hair_falls_onto_the_head(tmp_path):
    """hair_on_head: every strand's tip ends below its root, and no particle of any frame is
    inside the head (the sphere collider). Run with 200 of its 600 strands (the same
    strands' material, motion and colliders: a third of the half-hour the whole head takes
    on one core; the whole scene is measured in bench/RESULTS.md)."""
    from hairsim.collide import distances, pack
    from hairsim.scene import build

    text = (ROOT / "scenes" / "hair_on_head.toml").read_text()
    assert text.count("count = 600,") == 1
    scene = tmp_path / "hair_on_head.toml"
    scene.write_text(text.replace("count = 600,", "count = 200,"))
    t, x = run_whole(scene, tmp_path, timeout=2400)
    strand = meshio.read(tmp_path / "hair_on_head" / "mesh" / f"frame_{len(t) - 1:05d}.vtu").point_data["strand"]
    ids, first = np.unique(strand, return_index=True)
    last = len(strand) - 1 - np.unique(strand[::-1], return_index=True)[1]
    assert ids.min() >= 0 and len(ids) == 200 and np.all(last - first == 20)  # strands of 21 particles
    below = x[-1, last, 2] < x[-1, first, 2]
    assert below.all(), f"{(~below).sum()} strands end with the tip above the root"
    (head,) = [c for c in build(scene).colliders if type(c).__name__ == "Sphere"]
    col = pack([head])
    inside = [distances(col, x[k], t[k]).min() for k in range(len(t))]
    assert min(inside) > -1e-6, f"a particle is {-min(inside):.3g} m inside the head"


@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_a_scene_that_says_what_it_is_coloured_by_is(scene):
    """An opening comment that says "coloured by X" and the scene's [render] color_by agree."""
    text = scene.read_text()
    said = re.search(r"colou?red by (\w+)", text[:text.index("\n[")].replace("\n#", ""))
    if said:
        assert tomllib.loads(text).get("render", {}).get("color_by", "none") == said.group(1)
