"""Parameter sweeps and batch runs on Dask: ``hairsim sweep``.

A sweep is a scene plus parameters, each a scene key path (see hairsim.scene.overrides) with
a list of values, a linear or log range, or, with ``samples``, random draws from the
ranges. Several parameters form a grid (their Cartesian product) or a random sample.

Every run is an ordinary ``hairsim run`` of the scene with the run's values set
(``--set``), executed on a ``dask.distributed`` cluster: by default a LocalCluster with
one single-threaded worker process per core (NUMBA_NUM_THREADS=1 in each), or any
running scheduler. Each run writes ``DIR/runs/<id>/`` with the layout of ``hairsim run``,
atomically: into a private temporary folder that replaces the run's folder in one rename
(with ``gather``, the worker returns the files and the client writes them, only inside
the run's folder: ``hairsim.gather``). The sweep table goes to ``DIR/sweep.json`` and
``DIR/sweep.csv``. The local cluster listens on 127.0.0.1 only.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import json
import os
import shutil
import socket
import tempfile
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import output
from .errors import SceneError
from .gather import replace_dir, write_gathered
from .scene.overrides import check_path, coerce, parse_value

RANGE_KINDS = ("lin", "log")
MAX_RUNS = 100_000  # runs of one sweep (its table and futures live in memory)
MAX_RETRIES = 2  # a run whose worker dies is retried elsewhere up to this many times
FIGURES = ("final_energy", "max_strain", "max_speed", "sim_wall_s", "wall_s")


@dataclass
class Values:
    """One swept key with explicit ``values``."""

    path: str
    values: list

    def grid(self) -> list:
        return list(self.values)

    def draw(self, rng) -> object:
        return self.values[int(rng.integers(len(self.values)))]

    @property
    def count(self) -> int:
        return len(self.values)


@dataclass
class Span:
    """One swept key over a range: ``count`` values from lo to hi, evenly (``lin``) or
    geometrically (``log``) spaced; random draws are uniform in the value or its log."""

    path: str
    lo: float
    hi: float
    kind: str
    count: int

    def grid(self) -> list:
        spaced = np.geomspace if self.kind == "log" else np.linspace
        return [coerce(self.path, float(v)) for v in spaced(self.lo, self.hi, self.count)]

    def draw(self, rng) -> object:
        if self.kind == "log":
            return coerce(self.path, float(np.exp(rng.uniform(np.log(self.lo), np.log(self.hi)))))
        return coerce(self.path, float(rng.uniform(self.lo, self.hi)))


Param = Values | Span


def _split_top_level(text: str) -> list[str]:
    """Split at commas outside brackets and quotes: '1,[0,0,1],"a,b"' -> 3 items."""
    out, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        cur += ch
    out.append(cur)
    return [s.strip() for s in out if s.strip()]


def parse_param(text: str) -> Param:
    """``path=v1,v2,...`` or ``path=lo:hi:lin|log:count`` (``path=lo:hi:count`` is linear)."""
    where = "--param"
    path, eq, spec = text.partition("=")
    path, spec = path.strip(), spec.strip()
    if not eq or not path or not spec:
        raise SceneError(where, f"expected PATH=VALUES or PATH=LO:HI:lin|log:COUNT, got {text!r}")
    check_path(path, where)
    parts = spec.split(":")
    if len(parts) in (3, 4) and "[" not in spec and '"' not in spec:
        lo, hi = parse_value(parts[0]), parse_value(parts[1])
        kind = parts[2] if len(parts) == 4 else "lin"
        count = parse_value(parts[-1])
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in (lo, hi)):
            raise SceneError(where, f"'{path}': range ends must be finite numbers, got {parts[0]!r} and {parts[1]!r}")
        if kind not in RANGE_KINDS:
            raise SceneError(where, f"'{path}': range kind must be lin or log, got {kind!r}")
        if not isinstance(count, int) or isinstance(count, bool) or not 1 <= count <= MAX_RUNS:
            raise SceneError(where, f"'{path}': range count must be an integer from 1 to {MAX_RUNS:,}, "
                                    f"got {parts[-1]!r}")
        if kind == "log" and (lo <= 0 or hi <= 0):
            raise SceneError(where, f"'{path}': a log range needs positive ends, got {lo} and {hi}")
        return Span(path, float(lo), float(hi), kind, count)
    values = [coerce(path, parse_value(v)) for v in _split_top_level(spec)]
    if not values:
        raise SceneError(where, f"'{path}': no values in {spec!r}")
    return Values(path, values)


def plan(params: list[Param], samples: int | None = None, seed: int = 0) -> list[dict]:
    """The runs: a list of {path: value}, the grid in row-major order or ``samples`` draws."""
    if samples is not None:
        if not 1 <= samples <= MAX_RUNS:
            raise SceneError("--samples", f"must be from 1 to {MAX_RUNS:,}, got {samples}")
        rng = np.random.default_rng(seed)
        return [{p.path: p.draw(rng) for p in params} for _ in range(samples)]
    total = math.prod(p.count for p in params)
    if total > MAX_RUNS:
        raise SceneError("--param", f"the grid has {total:,} runs; at most {MAX_RUNS:,} (fewer values, or --samples)")
    grids = [p.grid() for p in params]
    return [dict(zip([p.path for p in params], combo)) for combo in itertools.product(*grids)]


def run_id(k: int) -> str:
    return f"{k:04d}"


# -- on the worker -------------------------------------------------------------------------
def _summary_figures(summary: dict) -> dict:
    frames = summary.get("frames") or []
    last = frames[-1] if frames else {}
    return {"final_energy": (last.get("kinetic", 0.0) + last.get("potential", 0.0)) if last else None,
            "max_strain": max((f.get("max_strain", 0.0) for f in frames), default=None),
            "max_speed": max((f.get("max_speed", 0.0) for f in frames), default=None),
            "sim_wall_s": summary.get("totals", {}).get("sim_wall_s")}


def execute(scene: str, values: dict, target: str, gather: bool, render: bool | None) -> dict:
    """Run one scene with ``values`` set; runs on a Dask worker. Writes into a private
    temporary folder, then either moves it onto ``target`` (shared filesystem) or returns
    its files (``gather``). A divergence or a bad value is a result, not an exception."""
    from .errors import HairsimError
    from .pipeline import run_and_render as run
    from .runner import RunOptions

    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    parent = Path(tempfile.mkdtemp(prefix="hairsim-run-")) if gather else Path(target).parent
    tmp = parent / f".tmp-{Path(target).name}-{uuid.uuid4().hex[:8]}"
    result = {"status": "failed", "error": None, "worker": worker, "files": None}
    try:
        res = run(scene, RunOptions(tmp, render=render, overrides=tuple(values.items())))
        result["status"] = res.status if res.status in ("completed", "diverged") else "failed"
        result["error"] = str(res.error) if res.error else None
        result.update(_summary_figures(res.summary))
    except (HairsimError, ValueError) as exc:
        result["error"] = " ".join(str(exc).split())
    result["wall_s"] = time.perf_counter() - t0
    if gather:
        if tmp.exists():
            result["files"] = {p.relative_to(tmp).as_posix(): p.read_bytes() for p in sorted(tmp.rglob("*"))
                               if p.is_file()}
        shutil.rmtree(parent, ignore_errors=True)
    elif tmp.exists():
        replace_dir(tmp, Path(target))
    return result


# -- on the client ------------------------------------------------------------------------
@dataclass
class SweepOptions:
    out: Path
    params: list
    samples: int | None = None
    seed: int = 0
    workers: int | None = None
    scheduler: str | None = None
    gather: bool = False
    resume: bool = False
    render: bool | None = None  # None: as the scene says
    progress: object = None  # callable(done, total, run_row) or None
    info: object = None  # callable(text) for the dashboard address and notes
    runs: list = field(default_factory=list)


def validate(scene: str, runs: list[dict]) -> None:
    """Every run's scene must validate (as `hairsim check` does); the first is also built."""
    from .scene import build, read_scene

    for values in runs:
        read_scene(scene, tuple(values.items()))
    if runs:
        build(scene, overrides=tuple(runs[0].items()))


def _completed(run_dir: Path) -> bool:
    try:
        return json.loads((run_dir / "summary.json").read_text()).get("status") == "completed"
    except (OSError, ValueError):
        return False


def _table_rows(rows: list[dict], paths: list[str]) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id"] + paths + ["status", *FIGURES, "worker", "attempts", "error"])
    for r in rows:
        w.writerow([r["id"]] + [json.dumps(r["params"][p]) if isinstance(r["params"][p], (list, str, bool))
                                else r["params"][p] for p in paths]
                   + [r["status"]] + [r.get(k) for k in FIGURES] + [r.get("worker"), r.get("attempts"),
                                                                     r.get("error") or ""])
    return buf.getvalue().encode()


#: Where the local cluster listens: its scheduler, workers and dashboard on the loopback
#: interface only (Dask's ":0" would serve the dashboard on every interface).
LOCAL_HOST = "127.0.0.1"


def local_cluster_kwargs(workers: int | None) -> dict:
    """The LocalCluster arguments of a sweep without ``--scheduler``: ``workers`` (default:
    one per core) single-threaded worker processes, everything bound to LOCAL_HOST."""
    return dict(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True, host=LOCAL_HOST,
                dashboard_address=f"{LOCAL_HOST}:0", silence_logs=40)


def dashboard_note(client) -> str | None:
    """The line naming the Dask dashboard, or None when there is none to see (bokeh,
    which draws it, is not installed: Dask then serves only a page saying so)."""
    import importlib.util

    link = client.dashboard_link
    if not link or importlib.util.find_spec("bokeh") is None:
        return None
    return f"Dask dashboard: {link}"


def _client(opts: SweepOptions):
    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": MAX_RETRIES})
    if opts.scheduler:
        return Client(opts.scheduler, timeout="20s"), None
    saved = os.environ.get("NUMBA_NUM_THREADS")
    os.environ["NUMBA_NUM_THREADS"] = "1"  # inherited by the worker processes
    try:
        cluster = LocalCluster(**local_cluster_kwargs(opts.workers))
    finally:
        if saved is None:
            os.environ.pop("NUMBA_NUM_THREADS", None)
        else:
            os.environ["NUMBA_NUM_THREADS"] = saved
    return Client(cluster), cluster


def sweep(scene: str, opts: SweepOptions) -> dict:
    """Plan, validate, run and tabulate a sweep; returns the sweep.json content."""
    scene = str(Path(scene).resolve())
    runs = plan(opts.params, opts.samples, opts.seed)
    if not runs:
        raise SceneError("--param", "the sweep has no runs")
    validate(scene, runs)
    out = Path(opts.out)
    paths = [p.path for p in opts.params]
    meta = {"scene": scene, "params": [p.__dict__ for p in opts.params], "samples": opts.samples,
            "seed": opts.seed, "runs_planned": len(runs)}
    sweep_json = out / "sweep.json"
    previous = {}
    if sweep_json.exists():
        previous = json.loads(sweep_json.read_text())
        same = {k: previous.get(k) for k in meta} == meta
        if opts.resume and not same:
            raise SceneError(str(sweep_json), "the sweep's scene or parameters differ from the one to resume")
        if not opts.resume:
            raise SceneError(str(out), "a sweep is already in this folder; use --resume to finish it or another --out")
    elif opts.resume:
        raise SceneError(str(out), "nothing to resume: no sweep.json")
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    for stale in runs_dir.glob(".tmp-*"):  # left by a worker that died
        shutil.rmtree(stale, ignore_errors=True)
    rows = [{"id": run_id(k), "params": values, "status": "pending", "attempts": 0} for k, values in enumerate(runs)]
    todo = [r for r in rows if not (opts.resume and _completed(runs_dir / r["id"]))]
    before = {r["id"]: r for r in previous.get("runs", [])}
    for r in rows:
        if r not in todo:  # kept from the interrupted sweep: its row as it was, marked
            r.update({k: v for k, v in before.get(r["id"], {}).items() if k not in ("id", "params")})
            r.update(_summary_figures(json.loads((runs_dir / r["id"] / "summary.json").read_text())))
            r.update(status="completed", resumed=True)

    def save():
        doc = {**meta, "runs": rows}
        output.atomic_write(sweep_json, output.json_bytes(doc))
        output.atomic_write(out / "sweep.csv", _table_rows(rows, paths))
        return doc

    save()
    if todo:
        from dask.distributed import as_completed

        client, cluster = _client(opts)
        try:
            note = dashboard_note(client) if opts.info else None
            if note:
                opts.info(note)
            futures = {}
            for r in todo:
                fut = client.submit(execute, scene, r["params"], str(runs_dir / r["id"]), opts.gather, opts.render,
                                    key=f"hairsim-run-{r['id']}-{uuid.uuid4().hex[:6]}", pure=False)
                futures[fut] = r
            done = len(rows) - len(todo)
            for fut in as_completed(futures):
                r = futures[fut]
                r.update(_outcome(fut, runs_dir / r["id"], opts.gather))
                r["attempts"] = _attempts(client, fut)
                done += 1
                save()
                if opts.progress:
                    opts.progress(done, len(rows), r)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    for stale in runs_dir.glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    return save()


def _outcome(fut, target: Path, gather: bool) -> dict:
    """A finished run's row: its result, its gathered files written onto ``target``."""
    try:
        res = fut.result()
    except Exception as exc:  # the worker died more than MAX_RETRIES times, or Dask failed
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}", "worker": None}
    files = res.pop("files", None)
    if gather and files is not None:
        try:
            write_gathered(files, target)
        except (ValueError, OSError) as exc:  # a refused file name: nothing of it is written
            res.update(status="failed", error=str(exc))
    return res


def _attempts(client, fut) -> int:
    """1 + the times the scheduler had to restart this run after losing its worker."""
    try:
        count = client.run_on_scheduler(lambda dask_scheduler, key=fut.key: dask_scheduler.tasks[key].suspicious
                                        if key in dask_scheduler.tasks else 0)
        return 1 + int(count)
    except Exception:
        return 1
