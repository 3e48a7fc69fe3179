"""The HTML run report (issue 17): one self-contained DIR/report.html, written by
`hairsim run` for completed and diverged runs and by `hairsim report DIR`, checked in
headless Chromium (Debian's `chromium`; `.ci/run` installs it when missing)."""

import json
import re
import shutil
import subprocess
import time

import numpy as np
import pytest

from tests.test_run import CHAIN, scene_file
from tests.test_scenes import hairsim

pytestmark = pytest.mark.slow  # runs the CLI and Chromium: not in `make test-fast`

TINY = CHAIN.format(frames=5, dt=1e-4).replace("[[collider]]", "[output]\nwidth = 64\nheight = 48\n\n[[collider]]")


def _no_network(text: str) -> None:
    assert not re.search(r"https?://", text), re.search(r".{60}https?://.{60}", text, re.S)
    assert not re.search(r"""(src|href)\s*=\s*["']?//""", text)  # no protocol-relative addresses either


def _screenshot(report, tmp_path):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium; .ci/run installs it)")
    shot = tmp_path / "shot.png"
    r = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", f"--screenshot={shot}",
                        "--window-size=1200,1600", f"--user-data-dir={tmp_path / 'profile'}",
                        "--hide-scrollbars", report.resolve().as_uri()],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0 and shot.exists(), r.stderr[-2000:]
    import imageio.v3 as iio

    return iio.imread(shot)[..., :3].astype(int)


def _near(rgb, colour, tol=40):
    return np.all(np.abs(rgb - np.array(colour)) < tol, axis=2)


def test_run_writes_a_self_contained_report_that_chromium_shows(tmp_path):
    out = tmp_path / "out"
    r = hairsim("run", scene_file(tmp_path, TINY), "--out", out, "--frames", 5, "--quiet")
    assert r.returncode == 0, r.stderr
    report = out / "report.html"
    summary = json.loads((out / "summary.json").read_text())
    assert "report.html" in summary["files"] and summary["status"] == "completed"
    assert summary["python"].count(".") == 2
    text = report.read_text()
    _no_network(text)
    assert text.count("<svg") == 1 and "Energy [J]" in text and "Max strain" in text and "Max speed" in text
    assert "Substeps per frame" in text and "Solver iterations" in text
    assert "data:video/mp4;base64," in text and 'poster="data:image/png;base64,' in text  # the rendered video
    assert "ks = 300.0" in text and "[[collider]]" in text  # the scene's text, escaped
    for key in ("symplectic_euler", summary["numba"], summary["numpy"], summary["python"], "completed"):
        assert key in text
    rgb = _screenshot(report, tmp_path)
    background = rgb[5, 5]
    assert np.any(np.abs(rgb - background) > 40, axis=2).mean() > 0.02  # not blank: text, axes, lines, video
    assert len(np.unique(rgb.reshape(-1, 3) // 8, axis=0)) > 100  # many colours
    assert _near(rgb, (31, 119, 180)).sum() > 2000  # matplotlib's blue lines (C0) over the panels
    assert _near(rgb, (255, 127, 14)).sum() > 200  # and the orange one (potential energy, C1)


def test_a_diverged_run_gets_its_report(tmp_path):
    out = tmp_path / "out"
    r = hairsim("run", scene_file(tmp_path, frames=30, dt=0.03), "--out", out, "--no-render", "--quiet")
    assert r.returncode == 3, r.stderr
    text = (out / "report.html").read_text()
    assert "diverged" in text and "worst particles" in text and "This run rendered no frames" in text
    assert "report.html" in json.loads((out / "summary.json").read_text())["files"]
    _no_network(text)


def test_report_off_and_report_command(tmp_path):
    out = tmp_path / "out"
    path = scene_file(tmp_path, CHAIN.format(frames=3, dt=1e-4).replace("[[collider]]",
                                                                    "[output]\nreport = false\n\n[[collider]]"))
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet").returncode == 0
    assert not (out / "report.html").exists()
    r = hairsim("report", out)
    assert r.returncode == 0 and "report.html" in r.stdout, r.stderr
    assert "Energy [J]" in (out / "report.html").read_text()
    # --overwrite removes the report with the rest of the previous run
    assert hairsim("run", path, "--out", out, "--no-render", "--quiet", "--overwrite").returncode == 0
    assert not (out / "report.html").exists()


@pytest.mark.parametrize("make", [
    lambda d: None,  # missing folder
    lambda d: d.write_text("a file"),
    lambda d: d.mkdir(),  # no summary.json
    lambda d: (d.mkdir(), (d / "summary.json").write_text("{not json")),
    lambda d: (d.mkdir(), (d / "summary.json").write_text('{"scene": "s.toml", "frames": []}')),
])
def test_report_of_a_bad_folder_is_one_line_exit_2(tmp_path, make):
    d = tmp_path / "run"
    make(d)
    r = hairsim("report", d)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and str(d) in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not (d / "report.html").exists()


def _fake_run(tmp_path, rows=40):
    """A run folder with a summary (an implicit integrator's rows) and nothing else."""
    d = tmp_path / "run"
    (d / "frames").mkdir(parents=True)
    scene = tmp_path / "s.toml"
    scene.write_text('# a <scene> & "text"\n[simulation]\nframes = 3\n')
    frames = [{"t": k / 30, "kinetic": 0.1 * k, "potential": -0.05 * k, "max_speed": 0.2, "max_strain": 0.01,
               "substeps": 10, "solver_iterations": 20 + k, "newton_iterations": 2, "wall_s": 0.01}
              for k in range(rows)]
    frames[3]["kinetic"] = None  # damaged values are gaps, not errors
    summary = {"scene": str(scene), "status": "completed", "integrator": "implicit_euler", "dt": 1e-3,
               "frames": frames, "totals": {"substeps": 400, "sim_wall_s": 0.4}, "overrides": [["a.b", 1]]}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def _report_text(d) -> str:
    from hairsim import report
    from hairsim.rundir import RunFolder

    with RunFolder.open(d, create=False) as folder:
        report.write(folder)
    return (d / "report.html").read_text()


def test_frames_without_a_video_and_a_video_too_large_to_embed(tmp_path, monkeypatch):
    import imageio.v3 as iio

    from hairsim import report

    d = _fake_run(tmp_path)
    for k in range(20):
        iio.imwrite(d / "frames" / f"frame_{k:05d}.png", np.full((12, 16, 3), 10 * k, np.uint8))
    text = _report_text(d)
    _no_network(text)
    assert text.count("data:image/png;base64,") == report.FRAMES_SHOWN and "frame_00019.png" in text
    assert "&lt;scene&gt; &amp; &quot;text&quot;" in text and "a.b = 1" in text and "implicit_euler" in text
    (d / "video.mp4").write_bytes(b"\0" * 2000)
    monkeypatch.setattr(report, "VIDEO_EMBED_MAX", 1000)
    text = _report_text(d)
    assert 'href="video.mp4"' in text and "data:video/mp4" not in text
    assert text.count("data:image/png;base64,") == 2 and "frame_00000.png" in text and "frame_00019.png" in text


def test_a_gif_is_embedded_and_the_report_is_cheap(tmp_path):
    from hairsim import report

    d = _fake_run(tmp_path, rows=301)
    (d / "video.gif").write_bytes(b"GIF89a" + b"\0" * 100)
    _report_text(d)  # matplotlib imported and warm
    t0 = time.perf_counter()
    text = _report_text(d)
    assert time.perf_counter() - t0 < 5.0  # about 0.3 s on an idle core; loaded CI machines are slower
    assert 'src="data:image/gif;base64,' in text and "<svg" in text and "CG" in text and "Newton" in text
    assert report.REPORT == "report.html"


def test_sweep_runs_and_the_runner_alone_write_no_report_and_release_the_folder(tmp_path):
    from hairsim.pipeline import run_and_render
    from hairsim.rundir import RunFolder
    from hairsim.runner import RunOptions, run

    path = scene_file(tmp_path, frames=2)
    for k, (go, report) in enumerate(((run, False), (run_and_render, False), (run_and_render, True))):
        out = tmp_path / f"out{k}"
        result = go(path, RunOptions(out, render=False, report=report))
        assert result.status == "completed" and (out / "report.html").exists() == report
        assert ("report.html" in result.summary["files"]) == report
        RunFolder.open(out, create=False).close()  # not left locked
