"""The command line runs, both as a console script and as python -m hairsim."""

import subprocess
import sys

from hairsim.cli import main

import pytest  # noqa: E402

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`


def test_demo_prints_a_table_that_settles(capsys):
    assert main(["demo", "--frames", "30"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[1].split()[:2] == ["frame", "t"]
    rows = [list(map(float, ln.split())) for ln in lines[2:]]
    assert len(rows) == 31
    # the released 1 m chain swings down: its tip passes near 1 m below the nail, never
    # much beyond (springs stretch a little), and damping only removes energy
    lowest = min(r[3] for r in rows)
    assert -1.1 < lowest < -0.85
    energies = [r[5] for r in rows]
    assert all(b <= a + 1e-9 for a, b in zip(energies, energies[1:]))


def test_python_dash_m_runs():
    r = subprocess.run([sys.executable, "-m", "hairsim", "demo", "--frames", "2"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "hanging chain" in r.stdout


def test_bad_integrator_exits_2_with_one_line(capsys):
    assert main(["demo", "--frames", "1", "--integrator", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0]
