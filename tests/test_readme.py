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
