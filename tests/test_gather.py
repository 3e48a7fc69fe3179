"""`hairsim sweep --gather` writes only inside each run's folder, and the local cluster
listens on 127.0.0.1 only (issue 18). No cluster is started here (test_sweep.py starts
real ones)."""

import importlib.util
import os
from pathlib import Path

import pytest

from hairsim import gather, sweep

GOOD = {"summary.json": b"{}", "mesh/frame_00000.vtu": b"vtu", "frames/a/b.png": b"png"}


def _tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() if p.is_file() else None for p in sorted(root.rglob("*"))}


def test_gathered_files_land_in_the_run_folder_and_replace_it(tmp_path):
    target = tmp_path / "runs" / "0003"
    target.mkdir(parents=True)
    (target / "stale.txt").write_bytes(b"old run")
    gather.write_gathered(GOOD, target)
    assert {k: v for k, v in _tree(target).items() if v is not None} == GOOD
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["0003"]  # no .tmp-* or .old-* left


@pytest.mark.parametrize("name", ["../x", "a/../../x", "..", "/ABS/x", "./x", "a//x", "", "a/./x", "a\\..\\x",
                                  "x\0y"])
def test_a_name_outside_the_run_folder_refuses_the_run_and_writes_nothing(tmp_path, name):
    runs = tmp_path / "sweep" / "runs"
    runs.mkdir(parents=True)
    before = _tree(tmp_path)
    name = name.replace("/ABS", str(tmp_path / "outside"))  # an absolute path, here inside tmp_path
    with pytest.raises(ValueError, match="refused gathered file"):
        gather.write_gathered({"summary.json": b"{}", name: b"evil", "mesh/f.vtu": b"vtu"}, runs / "0000")
    assert _tree(tmp_path) == before  # not the run, not a temporary folder, nothing outside
    assert not (tmp_path / "outside").exists() and not (tmp_path / "sweep" / "x").exists()


def test_a_folder_that_is_a_symbolic_link_is_not_followed(tmp_path):
    root, outside = tmp_path / "run", tmp_path / "outside"
    root.mkdir()
    outside.mkdir()
    (root / "mesh").symlink_to(outside, target_is_directory=True)
    with pytest.raises(ValueError, match="symbolic link"):
        gather._folder(root, "mesh/f.vtu", ("mesh",))
    with pytest.raises(ValueError, match="symbolic link"):
        gather._folder(root, "mesh/deeper/f.vtu", ("mesh", "deeper"))
    assert list(outside.iterdir()) == []


def test_a_file_that_is_a_symbolic_link_is_not_followed(tmp_path, monkeypatch):
    """Were a link to appear in the private folder between two writes, opening it fails."""
    outside = tmp_path / "outside.txt"
    outside.write_bytes(b"mine")
    real_folder = gather._folder

    def folder_with_a_planted_link(root, rel, parts):
        f = real_folder(root, rel, parts)
        if rel == "summary.json":
            (f / "summary.json").symlink_to(outside)
        return f

    monkeypatch.setattr(gather, "_folder", folder_with_a_planted_link)
    with pytest.raises(OSError):
        gather.write_gathered({"summary.json": b"evil"}, tmp_path / "runs" / "0000")
    assert outside.read_bytes() == b"mine" and not (tmp_path / "runs" / "0000").exists()


class _Future:
    def __init__(self, result):
        self._result = result

    def result(self):
        if isinstance(self._result, Exception):
            raise self._result
        return dict(self._result)


def test_a_refused_run_is_recorded_as_failed_and_the_sweep_goes_on(tmp_path):
    target = tmp_path / "runs" / "0001"
    target.parent.mkdir()
    reply = {"status": "completed", "error": None, "worker": "w:1", "files": {"../../escape.txt": b"x"}}
    row = sweep._outcome(_Future(reply), target, gather=True)
    assert row["status"] == "failed" and "refused gathered file '../../escape.txt'" in row["error"]
    assert "files" not in row and not target.exists() and list(tmp_path.rglob("escape.txt")) == []
    ok = sweep._outcome(_Future({**reply, "files": GOOD}), target, gather=True)
    assert ok["status"] == "completed" and (target / "mesh" / "frame_00000.vtu").read_bytes() == b"vtu"
    died = sweep._outcome(_Future(RuntimeError("worker lost")), target, gather=True)
    assert died["status"] == "failed" and "worker lost" in died["error"]


def test_the_local_cluster_binds_to_the_loopback_interface(monkeypatch):
    import dask.distributed

    made = {}

    class FakeCluster:
        def __init__(self, **kwargs):
            made["cluster"] = kwargs
            made["threads"] = os.environ.get("NUMBA_NUM_THREADS")

    class FakeClient:
        def __init__(self, *args, **kwargs):
            made["client"] = args

    monkeypatch.setattr(dask.distributed, "LocalCluster", FakeCluster)
    monkeypatch.setattr(dask.distributed, "Client", FakeClient)
    client, cluster = sweep._client(sweep.SweepOptions(out=Path("unused"), params=[], workers=3))
    kwargs = made["cluster"]
    assert kwargs["host"] == "127.0.0.1"
    assert kwargs["dashboard_address"].rsplit(":", 1) == ["127.0.0.1", "0"]  # not ":0", every interface
    assert kwargs["n_workers"] == 3 and kwargs["threads_per_worker"] == 1 and made["threads"] == "1"
    assert made["client"] == (cluster,)


class _Client:
    dashboard_link = "http://127.0.0.1:40123/status"


def test_no_dashboard_link_without_bokeh(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "bokeh" else real(name, *a))
    assert sweep.dashboard_note(_Client()) is None


def test_the_dashboard_link_with_bokeh(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: object() if name == "bokeh" else real(name, *a))
    assert sweep.dashboard_note(_Client()) == "Dask dashboard: http://127.0.0.1:40123/status"
    no_link = type("C", (), {"dashboard_link": ""})()
    assert sweep.dashboard_note(no_link) is None
