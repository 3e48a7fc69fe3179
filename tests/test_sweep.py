"""`hairsim sweep`: grids, samples, Dask workers, faults, resume, gather."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hairsim.errors import SceneError
from hairsim.sweep import parse_param, plan

pytestmark = pytest.mark.slow  # runs the CLI or whole scenes: not in `make test-fast`

ROOT = Path(__file__).resolve().parents[1]
CHAIN = (ROOT / "scenes" / "hanging_chain.toml").read_text()


def _scene(tmp_path, duration=0.3, dt=1e-4):
    text = CHAIN.replace("duration = 2.0", f"duration = {duration}").replace("dt = 1e-4", f"dt = {dt}")
    text = text.replace("[output]\n", "[output]\nrender = false\n")
    assert "render = false" in text and f"duration = {duration}" in text
    path = tmp_path / "chain.toml"
    path.write_text(text)
    return path


def sweep(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "hairsim", "sweep", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


GRID = ["--param", "simulation.dt=1e-4,2e-4", "--param", "object.chain.ks=1e4:3e4:lin:3"]


def test_param_parsing_and_plans():
    p = parse_param("object.hair.bending_stiffness=1e-9:1e-7:log:3")
    assert p.grid() == pytest.approx([1e-9, 1e-8, 1e-7])
    assert parse_param("simulation.gravity=[0,0,-9.81],[0,0,0]").grid() == [[0, 0, -9.81], [0, 0, 0]]
    assert parse_param("simulation.cg_max_iterations=10:30:3").grid() == [10, 20, 30]  # integers stay integers
    runs = plan([parse_param("simulation.dt=1,2"), parse_param("simulation.fps=10:30:3")])
    assert runs == [{"simulation.dt": 1, "simulation.fps": f} for f in (10.0, 20.0, 30.0)] + \
        [{"simulation.dt": 2, "simulation.fps": f} for f in (10.0, 20.0, 30.0)]
    drawn = plan([parse_param("simulation.dt=1e-5:1e-3:log:1")], samples=50, seed=7)
    assert drawn == plan([parse_param("simulation.dt=1e-5:1e-3:log:1")], samples=50, seed=7)
    assert all(1e-5 <= r["simulation.dt"] <= 1e-3 for r in drawn) and len({r["simulation.dt"] for r in drawn}) == 50
    for bad in ("simulation.dtt=1", "nothing=1", "object.dt=1", "simulation.dt=1:2:cubic:3", "simulation.dt=1:2:lin:0",
                "simulation.dt=-1:2:log:3", "simulation.dt"):
        with pytest.raises(SceneError):
            parse_param(bad)


def test_sweep_sizes_and_range_ends_are_bounded_before_anything_runs():
    for bad in ("simulation.dt=nan:1e-3:3", "simulation.dt=1e-5:inf:log:3", "simulation.dt=1e-5:1e-3:lin:1000000"):
        with pytest.raises(SceneError, match="finite|from 1 to"):
            parse_param(bad)
    wide = [parse_param(f"object.a.{k}=1:2:lin:100") for k in ("ks", "kd", "damping")]  # 10^6 runs
    with pytest.raises(SceneError, match="1,000,000 runs"):
        plan(wide)
    with pytest.raises(SceneError, match="--samples"):
        plan(wide[:1], samples=10**8)


def test_six_runs_on_two_workers_match_standalone_runs_byte_for_byte(tmp_path):
    from hairsim.runner import RunOptions, run

    scene = _scene(tmp_path)
    out = tmp_path / "sweep"
    r = sweep(scene, "--out", out, *GRID, "--workers", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    doc = json.loads((out / "sweep.json").read_text())
    rows = doc["runs"]
    assert len(rows) == 6 and all(row["status"] == "completed" for row in rows)
    assert [(row["params"]["simulation.dt"], row["params"]["object.chain.ks"]) for row in rows] == \
        [(dt, ks) for dt in (1e-4, 2e-4) for ks in (1e4, 2e4, 3e4)]
    assert len({row["worker"] for row in rows}) == 2  # both workers took runs
    csv_lines = (out / "sweep.csv").read_text().splitlines()
    assert len(csv_lines) == 7 and csv_lines[0].startswith("id,simulation.dt,object.chain.ks,status")
    for row in rows:
        alone = tmp_path / f"alone-{row['id']}"
        res = run(str(scene), RunOptions(alone, overrides=tuple(row["params"].items())))
        assert res.status == "completed"
        last = sorted((alone / "mesh").glob("*.vtu"))[-1]
        assert (out / "runs" / row["id"] / "mesh" / last.name).read_bytes() == last.read_bytes()
        assert sorted(p.name for p in (out / "runs" / row["id"]).rglob("*")) == sorted(
            p.name for p in alone.rglob("*"))  # exactly the layout of hairsim run


def _worker_pids(pid):
    import psutil

    kids = psutil.Process(pid).children(recursive=True)
    return [k.pid for k in kids if "resource_tracker" not in " ".join(k.cmdline())
            and "multiprocessing" in " ".join(k.cmdline())]


def test_a_killed_worker_loses_no_run_and_leaves_no_half_written_folder(tmp_path):
    scene = _scene(tmp_path, duration=1.0, dt=2e-6)  # ~1-2 s per run
    out = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "hairsim", "sweep", str(scene), "--out", str(out), *GRID,
                             "--workers", "2", "--quiet"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not (out / "runs" / "0000").exists():
            time.sleep(0.1)
        assert (out / "runs" / "0000").exists(), "no run finished"
        workers = _worker_pids(proc.pid)
        assert len(workers) == 2
        os.kill(workers[0], signal.SIGKILL)
        _, err = proc.communicate(timeout=600)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    assert sorted(row["id"] for row in rows) == [f"{k:04d}" for k in range(6)]
    assert all(row["status"] == "completed" for row in rows)
    assert sorted(p.name for p in (out / "runs").iterdir()) == [f"{k:04d}" for k in range(6)]  # no .tmp-*
    for row in rows:
        summary = json.loads((out / "runs" / row["id"] / "summary.json").read_text())
        assert summary["status"] == "completed"
        assert all((out / "runs" / row["id"] / f).is_file() for f in summary["files"])


def test_resume_runs_only_what_is_missing(tmp_path):
    scene = _scene(tmp_path)
    out = tmp_path / "sweep"
    assert sweep(scene, "--out", out, *GRID, "--workers", "1", "--quiet").returncode == 0
    import shutil

    shutil.rmtree(out / "runs" / "0004")  # as if the sweep had been interrupted before run 4 finished
    summary = out / "runs" / "0001" / "summary.json"
    text = json.loads(summary.read_text())
    text["status"] = "running"  # ... and while run 1 was going
    summary.write_text(json.dumps(text))
    stamps = {p.name: (p / "summary.json").stat().st_mtime_ns for p in (out / "runs").iterdir()}
    r = sweep(scene, "--out", out, *GRID, "--workers", "1", "--resume", "--quiet")
    assert r.returncode == 0, r.stderr
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    assert all(row["status"] == "completed" for row in rows)
    assert sorted(row["id"] for row in rows if not row.get("resumed")) == ["0001", "0004"]
    for name, stamp in stamps.items():
        if name != "0001":
            assert (out / "runs" / name / "summary.json").stat().st_mtime_ns == stamp  # not redone
    again = sweep(scene, "--out", out, *GRID, "--quiet")
    assert again.returncode == 2 and "--resume" in again.stderr


@pytest.mark.parametrize("param, message", [("simulation.dtt=1e-4", "unknown key 'dtt'"),
                                            ("object.rope.ks=1", "no [[object]] named 'rope'"),
                                            ("simulation.dt=-1e-4,1e-4", "must be"),
                                            ("simulation.integrator=euler", "integrator"),
                                            ("simulation.dt=1:2:cubic:3", "lin or log")])
def test_bad_parameters_exit_2_before_any_work(tmp_path, param, message):
    scene = _scene(tmp_path)
    out = tmp_path / "sweep"
    r = sweep(scene, "--out", out, "--param", param, "--workers", "1")
    assert r.returncode == 2
    assert message in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_gather_writes_the_same_files_as_the_shared_folder(tmp_path):
    scene = _scene(tmp_path)
    grid = ["--param", "object.chain.ks=1e4,2e4"]
    shared, gathered = tmp_path / "shared", tmp_path / "gathered"
    assert sweep(scene, "--out", shared, *grid, "--workers", "2", "--quiet").returncode == 0
    assert sweep(scene, "--out", gathered, *grid, "--workers", "2", "--gather", "--quiet").returncode == 0
    for run in ("0000", "0001"):
        a, b = shared / "runs" / run, gathered / "runs" / run
        names = sorted(str(p.relative_to(a)) for p in a.rglob("*") if p.is_file())
        assert names == sorted(str(p.relative_to(b)) for p in b.rglob("*") if p.is_file())
        for name in names:
            if name not in ("summary.json", "journal.jsonl", ".hairsim.lock"):  # wall times, folder, pid
                assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_a_diverged_run_is_a_result_and_is_not_retried(tmp_path):
    scene = _scene(tmp_path)
    out = tmp_path / "sweep"
    # ks = 2e4 N/m on 10 g links: symplectic Euler's stable step is ~1.4e-3 s; 5e-3 diverges
    r = sweep(scene, "--out", out, "--param", "simulation.dt=1e-4,5e-3", "--workers", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    assert [row["status"] for row in rows] == ["completed", "diverged"]
    assert rows[1]["attempts"] == 1 and "diverged" in rows[1]["error"]
    assert json.loads((out / "runs" / "0001" / "summary.json").read_text())["status"] == "diverged"


def test_runs_on_an_existing_scheduler(tmp_path):
    """`dask scheduler` and `dask worker` started by hand, as on a cluster."""
    import re

    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    log = tmp_path / "scheduler.log"
    with open(log, "w") as fh:
        sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--dashboard-address", ":0"], stdout=fh, stderr=subprocess.STDOUT,
                                 env=env)
    worker = None
    try:
        address = None
        deadline = time.time() + 60
        while time.time() < deadline and address is None:
            m = re.search(r"Scheduler at:\s+(tcp://\S+)", log.read_text())
            address = m.group(1) if m else None
            time.sleep(0.2)
        assert address, "the scheduler did not start: " + log.read_text()[-500:]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--nworkers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        scene = _scene(tmp_path)
        out = tmp_path / "sweep"
        r = sweep(scene, "--out", out, "--param", "object.chain.ks=1e4,2e4", "--scheduler", address, "--quiet")
        assert r.returncode == 0, r.stderr
        rows = json.loads((out / "sweep.json").read_text())["runs"]
        assert [row["status"] for row in rows] == ["completed", "completed"]
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)


def test_a_real_local_cluster_listens_on_127_0_0_1_only():
    """The sweep's own LocalCluster: scheduler, worker and the dashboard's HTTP server (it
    runs even without bokeh) bound to the loopback interface, not to every interface."""
    from dask.distributed import LocalCluster

    from hairsim.sweep import local_cluster_kwargs

    with LocalCluster(**local_cluster_kwargs(1)) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        workers = list(cluster.scheduler_info["workers"])
        assert workers and all(w.startswith("tcp://127.0.0.1:") for w in workers)
        http = cluster.scheduler.http_server
        bound = {sock.getsockname()[0] for sock in http._sockets.values()}
        assert bound == {"127.0.0.1"}, bound
