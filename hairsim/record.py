"""What a run writes into its folder, frame by frame, and how a folder is prepared for
a fresh run or checked for ``--resume``.

Per frame (``Writer.commit``): the frame's mesh file and collider file
(``hairsim.paraview``), its journal line (the commit point, ``hairsim.journal``, listing
both with their sizes and hashes), then the checkpoint. ``summary.json`` and ``sim.pvd`` are
derived from the journal and rewritten at most every ``REFRESH_S`` seconds while the
run goes, and always when it stops.
"""

from __future__ import annotations

import hashlib
import io
import json
import time

import numpy as np

from . import output, paraview
from .errors import SceneError
from .journal import JOURNAL, Journal
from .rundir import RunFolder, run_path

CHECKPOINT = "checkpoint.npz"

#: Derived files (summary.json, sim.pvd) are rebuilt from the journal at most this
#: often while a run goes [s], and always when it stops: appending one journal line per
#: frame keeps a long run's output O(frames), not O(frames^2).
REFRESH_S = 1.0


class Writer:
    """Writes one run's files through its locked folder: per frame the mesh, the journal
    line (the commit point), then the checkpoint; ``summary.json`` and ``sim.pvd`` are
    rebuilt from the journal."""

    def __init__(self, folder: RunFolder, journal: Journal, scene, enabled: bool, keep: bool):
        self.folder, self.journal, self.scene, self.enabled, self.keep = folder, journal, scene, enabled, keep
        self.extra = set()  # files besides the frames' (checkpoint, journal, pvd, renders)
        self.frames = []  # in-memory frames for the renderer (when rendering is on)
        self.status = "running"
        self.diagnosis = None
        self.render_wall_s = None
        self._refreshed = -np.inf
        self._arrays = None  # (paraview.FrameArrays, scene box), made at the first written frame

    def write(self, rel: str, data: bytes):
        self.folder.write(rel, data)
        self.extra.add(rel)

    def summary(self) -> dict:
        rows = self.journal.rows
        summary = {**self.journal.header, "frames": rows, "status": self.status}
        if self.diagnosis:
            summary["diagnosis"] = self.diagnosis
        summary["files"] = sorted(self.journal.files() | self.extra)
        summary["totals"] = {"frames": len(rows), "substeps": sum(f["substeps"] for f in rows),
                             "sim_wall_s": sum(f["wall_s"] for f in rows)}
        if self.render_wall_s is not None:
            summary["totals_render_wall_s"] = self.render_wall_s
        return summary

    def refresh(self, force: bool = True) -> dict | None:
        """Rewrite summary.json (and sim.pvd) from the journal and return the summary;
        without ``force``, only when ``REFRESH_S`` has passed since the last time (else
        None, and nothing is built)."""
        now = time.perf_counter()
        if not force and now - self._refreshed < REFRESH_S:
            return None
        if self.enabled:
            entries = [(row["t"], rel, paraview.part_of(rel))
                       for row, files in zip(self.journal.rows, self.journal.frame_files)
                       for rel in files if rel.endswith(".vtu")]
            self.write("sim.pvd", output.pvd_bytes(entries))
        summary = self.summary()
        self.folder.write("summary.json", output.json_bytes(summary))
        self._refreshed = now
        return summary

    def commit(self, k: int, row: dict) -> None:
        """Frame k: its mesh file and collider file, its journal line, then the checkpoint."""
        files = {}
        sc = self.scene
        idx = sc.output_indices()
        s = sc.system.state
        if self.keep:
            self.frames.append(output.Frame(s.t, s.x[idx].copy(), s.v[idx].copy(), dict(sc.output_cells())))
        if self.enabled:
            if self._arrays is None:
                self._arrays = paraview.FrameArrays(sc), paraview.scene_box(sc)
            arrays, box = self._arrays
            rel = f"mesh/{output.frame_name(k, 'vtu')}"
            files[rel] = output.vtu_bytes(s.x[idx], s.v[idx], sc.object_ids(), sc.output_cells(),
                                          arrays.point_data(s, idx), arrays.field_data)
            if sc.colliders:
                files[f"mesh/{paraview.collider_name(k)}"] = paraview.colliders_vtu(sc.colliders, s.t, box)
            for name, data in files.items():
                self.folder.write(name, data)
        self.journal.commit(k, row, files)
        arrays = {"frame": np.int64(k), **sc.system.save()}
        self.write(CHECKPOINT, output.npz_bytes(digest=np.array(arrays_digest(arrays)), **arrays))
        self.extra.add(JOURNAL)


def list_files(folder: RunFolder, summary: dict, files) -> None:
    """Add ``files`` to a saved run's summary (what --overwrite removes later) and write it."""
    folder.write("summary.json", output.json_bytes({**summary, "files": sorted(set(summary.get("files") or [])
                                                                                | set(files))}))


def prepare(folder: RunFolder, overwrite: bool) -> None:
    """A fresh run's folder: empty, or (with --overwrite) cleared of the previous run's
    files only. Temporary files a killed process left are removed in any case."""
    folder.remove_stale_temps()
    if folder.is_empty():
        return
    if not overwrite:
        raise SceneError(str(folder.path), "output folder exists and is not empty; use --overwrite (removes only "
                                           "the files of the previous hairsim run) or --resume, or choose --out")
    for rel in _previous_files(folder) | {"summary.json", CHECKPOINT, JOURNAL, "sim.pvd", "report.html"}:
        folder.remove(rel)
    folder.remove_empty_subdirs()


def _previous_files(folder: RunFolder) -> set[str]:
    """What the previous run wrote, from its summary's ``files`` and its journal (either
    may be damaged: only well-formed run-folder paths are taken)."""
    names = set()
    try:
        files = json.loads(folder.read("summary.json") or b"{}").get("files", [])
        names.update(f for f in files if isinstance(f, str)) if isinstance(files, list) else None
    except (ValueError, AttributeError):
        pass
    for line in (folder.read(JOURNAL) or b"").split(b"\n"):
        try:
            names.update(f for f in json.loads(line).get("files", {}) if isinstance(f, str))
        except (ValueError, AttributeError):
            pass
    return {n for n in names if run_path(n)}


def arrays_digest(arrays: dict) -> str:
    """sha256 over every array's name, dtype, shape and bytes (a checkpoint's seal)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _load_checkpoint(folder: RunFolder) -> dict | None:
    """The checkpoint's arrays, or None when there is none; a damaged or changed one
    (its digest does not match) refuses the folder."""
    data = folder.read(CHECKPOINT)
    where = str(folder.path / CHECKPOINT)
    if data is None:
        return None
    try:
        with np.load(io.BytesIO(data)) as ck:
            saved = {k: ck[k] for k in ck.files}
        sealed = str(saved.pop("digest"))
        int(saved["frame"]), float(saved["t"])
    except Exception:  # a damaged zip, a missing array: numpy and zipfile raise many kinds
        raise SceneError(where, "the checkpoint is damaged; cannot resume (start again with --overwrite)") from None
    if sealed != arrays_digest(saved):
        raise SceneError(where, "the checkpoint was changed since it was written; cannot resume (start again "
                                "with --overwrite)")
    return saved


def resume_point(folder: RunFolder, journal: Journal, mesh_series: bool) -> dict | None:
    """The checkpoint, checked against the journal, which is cut back to its frame; None
    when no frame was committed with a checkpoint yet (a kill while the run started),
    and the run starts again from frame 0."""
    saved = _load_checkpoint(folder) if journal.rows else None
    if saved is None:
        return None
    frame, last = int(saved["frame"]), len(journal.rows) - 1
    if frame not in (last, last - 1) or journal.rows[frame].get("t") != float(saved["t"]):
        raise SceneError(str(folder.path / CHECKPOINT), f"the checkpoint (frame {frame}) does not match the journal "
                                                        f"(frames 0..{last}); the folder was modified")
    journal.rewind(frame)
    for k, files in enumerate(journal.frame_files):
        if mesh_series and f"mesh/{output.frame_name(k, 'vtu')}" not in files:
            raise SceneError(str(folder.path / JOURNAL), f"frame {k}'s line lists no mesh file; the folder was "
                                                         "modified (start again with --overwrite)")
    journal.verify()
    return saved
