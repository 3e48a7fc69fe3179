"""The README's Python example runs as printed."""

import re
from pathlib import Path

import pytest  # noqa: E402

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`


def test_readme_example_runs(capsys):
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})
    assert "[" in capsys.readouterr().out


def test_readme_quick_start_runs_as_written():
    import shutil
    import subprocess

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    block = re.search(r"<!-- quickstart.*?-->\n```sh\n(.*?)```", text, re.S)
    assert block, "the README lost its quick start"
    lines = [ln for ln in block.group(1).splitlines() if ln.strip()]
    assert lines[0] == "make demo" and any(ln.startswith(".venv/bin/hairsim run") for ln in lines)
    shutil.rmtree(root / "out" / "chain", ignore_errors=True)  # as on a fresh clone
    for line in lines:
        r = subprocess.run(line, shell=True, cwd=root, capture_output=True, text=True, timeout=1800)
        assert r.returncode == 0, (line, r.stdout[-2000:], r.stderr[-2000:])
    assert (root / "out" / "demo" / "video.mp4").stat().st_size > 10_000
    assert (root / "out" / "chain" / "mesh" / "frame_00030.vtu").exists()
