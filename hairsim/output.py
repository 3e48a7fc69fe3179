"""Everything a run writes, atomically (temporary file, then rename), so an interrupted
or diverged run leaves every frame written so far valid.

Layout of DIR (the contract):

* ``mesh/frame_00000.vtu``: one file per frame (frame 0 = initial state), all written
  particles in scene order (created particles appended), point arrays ``velocity``
  (n, 3) float64 and ``object_id`` (n,) int32 (created particles: the number of
  objects), ``strain`` (n,) float64 (the largest |relative length change| of the
  stretch springs touching the particle), ``nailed`` (n,) uint8 (inv_mass == 0) and
  ``strand`` (n,) int32 (a hair particle's strand, 0.. over the scene; -1 for others);
  field data ``object_names`` (UInt8: the names in object_id order, UTF-8, each
  NUL-terminated); cells: the objects' segments, triangles and tetrahedra, plus
  attached springs as lines (``hairsim.paraview`` has the details);
* ``mesh/colliders_00000.vtu``: one file per frame when the scene has colliders: every
  collider as triangles at the frame's time (spheres and capsules tessellated, a plane
  as a square a few times the scene's size), point array ``collider_id`` (int32), field
  data ``collider_kinds``; a frame file like the mesh (in the journal, verified by
  ``--resume``);
* ``sim.pvd``: a ParaView collection over the frames with their times: per frame the
  objects' mesh as ``part="0"`` and, with colliders, the collider file as ``part="1"``
  (attributes in the order ``part file timestep``, see ``pvd_bytes``);
* ``frames/frame_00000.png`` and ``video.mp4`` (or ``.gif``) when rendering is on;
* ``summary.json``: scene path and sha256, versions, integrator, dt, one entry per frame,
  totals, ``status`` and the list of files written (what ``--overwrite`` removes);
* ``checkpoint.npz``: the last complete frame's full state, for ``--resume``;
* ``journal.jsonl``: the run's header, then one line per committed frame (its summary
  row, and its files with size and sha256): what ``--resume`` rebuilds the summary,
  the PVD and the file list from (``hairsim.journal``);
* ``.hairsim.lock``: the lock a running process holds (``hairsim.rundir``).

Files are written with mode 0666 less the umask (0644 by default).
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np


class Frame:
    """One written frame as the renderer needs it: time t [s], points (n, 3) [m],
    velocity (n, 3) [m/s] and cells {type: (k, m) indices}."""

    def __init__(self, t, points, velocity, cells):
        self.t, self.points, self.velocity, self.cells = float(t), points, velocity, cells


def umask() -> int:
    """The process's umask (read without changing it for longer than a call)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Replace ``path`` with ``data`` (temporary file, fsync, rename; mode 0666 less the
    umask). Run folders write through ``hairsim.rundir.RunFolder`` instead, which also
    refuses symlinks; this is for single files the user names (sweep tables, scenes)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~umask())
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def frame_name(k: int, ext: str) -> str:
    return f"frame_{k:05d}.{ext}"


def vtu_bytes(points, velocity, object_id, cells, point_data=None, field_data=None) -> bytes:
    """A frame's .vtu file in memory: point arrays ``velocity``, ``object_id`` (int32),
    then ``point_data`` (``hairsim.paraview.FrameArrays``), and ``field_data``."""
    arrays = {"velocity": velocity, "object_id": object_id.astype(np.int32), **(point_data or {})}
    return vtu_bytes_of(points, cells, arrays, field_data)


def vtu_bytes_of(points, cells, point_data, field_data=None) -> bytes:
    """A .vtu file in memory (meshio's XML writer, zlib-compressed binary), with
    ``field_data`` {name: 1-d int or uint8 array} as VTK field data (meshio 5.3 writes
    none, so it is added as ASCII DataArrays, which meshio and VTK read back)."""
    import meshio

    mesh = meshio.Mesh(points, [(k, c) for k, c in cells if len(c)], point_data=point_data)
    with tempfile.TemporaryDirectory() as d:  # meshio's vtu writer wants a path
        p = Path(d) / "f.vtu"
        meshio.write(str(p), mesh)
        data = p.read_bytes()
    if field_data:
        data = _with_field_data(data, field_data)
    return data


_VTK_INT = {np.dtype(np.uint8): "UInt8", np.dtype(np.int32): "Int32", np.dtype(np.int64): "Int64"}


def _with_field_data(data: bytes, field_data: dict) -> bytes:
    rows = []
    for name, values in field_data.items():
        values = np.asarray(values).reshape(-1)
        kind = _VTK_INT[values.dtype]
        text = " ".join(str(int(v)) for v in values)
        rows.append(f'<DataArray type="{kind}" Name="{escape(name, {chr(34): "&quot;"})}" '
                    f'NumberOfTuples="{len(values)}" format="ascii">{text}</DataArray>')
    tag = b"<UnstructuredGrid>\n"
    if data.count(tag) != 1:  # pragma: no cover - meshio's writer changed
        raise RuntimeError("meshio's .vtu has no single <UnstructuredGrid> to add field data to")
    block = ("<FieldData>\n" + "\n".join(rows) + "\n</FieldData>\n").encode()
    return data.replace(tag, tag + block)


def pvd_bytes(entries) -> bytes:
    """ParaView collection: entries (time, relative file[, part]). Part 0 (the objects)
    rows read ``timestep group part file``; part 1 (the colliders) rows put ``file``
    before ``timestep``, so a reader that matches ``timestep="..." ... file="..."``
    within one tag (as older hairsim versions did) sees the objects' frames only."""
    rows = []
    for t, f, *part in entries:
        part = part[0] if part else 0
        if part == 0:
            rows.append(f'    <DataSet timestep="{t:.17g}" group="" part="0" file="{f}"/>')
        else:
            rows.append(f'    <DataSet part="{part}" file="{f}" timestep="{t:.17g}" group=""/>')
    rows = "\n".join(rows)
    return (f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n").encode()


def json_bytes(obj) -> bytes:
    return (json.dumps(obj, indent=1, allow_nan=False, default=_jsonable) + "\n").encode()


def json_line(obj) -> bytes:
    """One compact JSON line (a journal record)."""
    return (json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_jsonable) + "\n").encode()


def _jsonable(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o)}")


def npz_bytes(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return repr(f) if np.isfinite(f) else ("nan" if np.isnan(f) else ("inf" if f > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: the same escapes
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def toml_bytes(data: dict, header: str = "") -> bytes:
    """A scene dict as TOML: plain tables as [name], lists of tables as [[name]]; floats
    round-trip exactly (repr). Enough for scene files, not a general TOML writer."""
    lines = [f"# {line}" for line in header.splitlines()]
    for name, value in data.items():
        if isinstance(value, dict):
            lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list) and all(isinstance(row, dict) for row in value):
            for row in value:
                lines += ["", f"[[{name}]]"] + [f"{k} = {_toml_value(v)}" for k, v in row.items()]
        else:
            lines.insert(len(header.splitlines()), f"{name} = {_toml_value(value)}")
    return ("\n".join(lines).lstrip("\n") + "\n").encode()
