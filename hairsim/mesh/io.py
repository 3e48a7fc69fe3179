"""Read meshes with meshio (VTK's own readers as a fallback) into a validated Topology.

Conversions: quads -> 2 triangles; hexahedra -> 12 tetrahedra around a centre point,
each face split along the diagonal through its lowest global index, so neighbouring
hexahedra agree on every shared face; VTK polylines -> segments; inverted tetrahedra are
reoriented (noted once). Everything else raises MeshError naming the file and problem.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from pathlib import Path

import numpy as np

from ..errors import MeshError
from .topology import Topology

SUPPORTED = ("vertex", "line", "polyline", "triangle", "quad", "polygon (triangles and quads)",
             "tetra", "hexahedron")
VTK_SUFFIXES = {".vtk", ".vtu", ".vtp", ".vtm"}


def _meshio():
    import meshio

    return meshio


def _read_meshio(path: Path):
    """Return (points, [(cell_type, data)]) or raise MeshError. meshio raises SystemExit on
    legacy POLYDATA and only warns when it drops polyline cells: both count as failures."""
    meshio = _meshio()
    chatter = io.StringIO()  # meshio prints its complaints before raising; keep them
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stdout(chatter), \
            contextlib.redirect_stderr(chatter):
        warnings.simplefilter("always")
        try:
            mesh = meshio.read(str(path))
        except SystemExit:  # meshio's legacy VTK reader calls exit() on POLYDATA
            said = " ".join(chatter.getvalue().split())[:160] or "unsupported dataset"
            raise MeshError(path, f"meshio could not read it ({said})") from None
        except Exception as exc:  # meshio raises many types: ReadError, KeyError, ValueError...
            raise MeshError(path, f"meshio could not read it ({type(exc).__name__}: {str(exc)[:160]})") from None
    dropped = [str(w.message) for w in caught if "skip" in str(w.message).lower() or "not supported" in str(w.message).lower()]
    if dropped:
        raise MeshError(path, f"meshio dropped cells ({dropped[0][:120]})")
    return mesh.points, [(block.type, np.asarray(block.data)) for block in mesh.cells]


def _read_vtk(path: Path):
    """VTK's own readers (what pyvista.read wraps), for files meshio 5.3 cannot read."""
    try:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkObject
        from vtkmodules.vtkCommonDataModel import vtkDataSet
        from vtkmodules.vtkIOLegacy import vtkGenericDataObjectReader
        from vtkmodules.vtkIOXML import vtkXMLGenericDataObjectReader
    except ImportError as exc:  # pragma: no cover - vtk ships with pyvista
        raise MeshError(path, f"no VTK reader available ({exc})") from None
    reader = vtkGenericDataObjectReader() if path.suffix.lower() == ".vtk" else vtkXMLGenericDataObjectReader()
    errors = []
    # VTK reports through its logger (stderr); collect the messages for our one line instead
    for event in ("ErrorEvent", "WarningEvent"):
        reader.AddObserver(event, lambda obj, ev: errors.append(ev))
    reader.GetExecutive().AddObserver("ErrorEvent", lambda obj, ev: errors.append(ev))
    previous = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        reader.SetFileName(str(path))
        reader.Update()
    finally:
        vtkObject.SetGlobalWarningDisplay(previous)
    data = reader.GetOutput()
    if errors or data is None or not isinstance(data, vtkDataSet) or data.GetNumberOfPoints() == 0:
        raise MeshError(path, "VTK could not read it" + (" (reported errors)" if errors else " (no points)"))
    points = vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64)
    blocks = {}
    for c in range(data.GetNumberOfCells()):
        cell = data.GetCell(c)
        ids = [cell.GetPointId(k) for k in range(cell.GetNumberOfPoints())]
        kind = {1: "vertex", 3: "line", 4: "polyline", 5: "triangle", 6: "triangle_strip", 7: "polygon",
                8: "pixel", 9: "quad", 10: "tetra", 11: "voxel", 12: "hexahedron"}.get(cell.GetCellType(),
                                                                                      f"vtk type {cell.GetCellType()}")
        if kind == "polyline":
            blocks.setdefault("line", []).extend([ids[k], ids[k + 1]] for k in range(len(ids) - 1))
        elif kind == "triangle_strip":
            blocks.setdefault("triangle", []).extend(
                (ids[k], ids[k + 1], ids[k + 2]) if k % 2 == 0 else (ids[k + 1], ids[k], ids[k + 2])
                for k in range(len(ids) - 2))
        elif kind == "polygon":
            blocks.setdefault("polygon", []).append(ids)
        elif kind == "pixel":  # VTK pixel ordering is (0, 1, 3, 2) of a quad
            blocks.setdefault("quad", []).append([ids[0], ids[1], ids[3], ids[2]])
        elif kind == "voxel":
            blocks.setdefault("hexahedron", []).append([ids[i] for i in (0, 1, 3, 2, 4, 5, 7, 6)])
        else:
            blocks.setdefault(kind, []).append(ids)
    cells = []
    for kind, rows in blocks.items():
        if kind == "polygon":
            for row in rows:
                cells.append(("polygon", np.asarray([row])))
        else:
            cells.append((kind, np.asarray(rows, dtype=np.int64)))
    return points, cells


def _hex_to_tets(hexes: np.ndarray, points: np.ndarray, first_extra: int):
    """12 tetrahedra per hexahedron around its centre (an extra point)."""
    faces = np.array([[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]])
    tets, centres = [], points[hexes].mean(axis=1)
    for h, hexa in enumerate(hexes):
        c = first_extra + h
        for face in hexa[faces]:
            k = int(np.argmin(face))  # diagonal through the lowest global index
            a, b, cc, d = face[k], face[(k + 1) % 4], face[(k + 2) % 4], face[(k + 3) % 4]
            tets.append((a, b, cc, c))
            tets.append((a, cc, d, c))
    tets = np.asarray(tets, dtype=np.int64).reshape(-1, 4)
    allp = np.concatenate([points, centres])
    flip = signed_volumes(allp, tets) < 0  # our own orientation choice, not the input's
    tets[flip] = tets[flip][:, [0, 2, 1, 3]]
    return tets, centres


def signed_volumes(x: np.ndarray, tets: np.ndarray) -> np.ndarray:
    a, b, c, d = (x[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


def _convert(path, points, cells) -> Topology:
    lines, tris, tets, hexes, notes = [], [], [], [], []
    for kind, data in cells:
        data = np.asarray(data, dtype=np.int64)
        if kind == "vertex":
            continue
        if kind == "line":
            lines.append(data.reshape(-1, 2))
        elif kind == "polyline" or kind.startswith("line") and data.shape[1] > 2:
            lines += [np.stack([row[:-1], row[1:]], axis=1) for row in data]
        elif kind == "triangle":
            tris.append(data.reshape(-1, 3))
        elif kind == "quad":
            tris += [data[:, [0, 1, 2]], data[:, [0, 2, 3]]]
        elif kind.startswith("polygon"):
            if data.shape[1] not in (3, 4):
                raise MeshError(path, f"polygon cells with {data.shape[1]} vertices are not supported "
                                      f"(supported: {', '.join(SUPPORTED)})")
            tris += [data[:, [0, 1, 2]]] + ([data[:, [0, 2, 3]]] if data.shape[1] == 4 else [])
        elif kind == "tetra":
            tets.append(data.reshape(-1, 4))
        elif kind == "hexahedron":
            hexes.append(data.reshape(-1, 8))
        else:
            raise MeshError(path, f"unsupported cell type {kind!r} (supported: {', '.join(SUPPORTED)})")
    cat = lambda parts, w: np.concatenate(parts).reshape(-1, w) if parts else np.zeros((0, w), np.int64)
    top = Topology(points, cat(lines, 2), cat(tris, 3), cat(tets, 4), source=str(path), notes=notes)
    if hexes:
        hexa = cat(hexes, 8)
        _check_indices(path, top.points, hexa, "hexahedron")
        extra_tets, centres = _hex_to_tets(hexa, top.points, len(top.points))
        top.tetra = np.concatenate([top.tetra, extra_tets])
        top.extra_points = centres
        notes.append(f"split {len(hexa)} hexahedra into {len(extra_tets)} tetrahedra around their centres")
    return top


def _check_indices(path, points, cells, what):
    if cells.size and (cells.min() < 0 or cells.max() >= len(points)):
        bad = cells.max() if cells.max() >= len(points) else cells.min()
        raise MeshError(path, f"{what} cell refers to point {bad}, but the mesh has {len(points)} points")


def validate(top: Topology) -> Topology:
    """Raise MeshError for anything that cannot become a spring network; reorient
    inverted tetrahedra (with a note)."""
    path = top.source or "<generated>"
    if len(top.points) == 0:
        raise MeshError(path, "the mesh has no points")
    if not np.all(np.isfinite(top.points)):
        bad = int(np.argwhere(~np.isfinite(top.points))[0, 0])
        raise MeshError(path, f"point {bad} has a NaN or infinite coordinate")
    if len(top.lines) + len(top.triangles) + len(top.tetra) == 0:
        raise MeshError(path, "the mesh has no line, triangle or tetrahedron cells")
    allp = top.all_points
    for cells, what in ((top.lines, "line"), (top.triangles, "triangle"), (top.tetra, "tetrahedron")):
        _check_indices(path, allp, cells, what)
    scale = float(np.ptp(allp, axis=0).max()) or 1.0
    if len(top.lines):
        seg = top.lines
        length = np.linalg.norm(allp[seg[:, 0]] - allp[seg[:, 1]], axis=1)
        if np.any(seg[:, 0] == seg[:, 1]) or np.any(length <= 1e-12 * scale):
            k = int(np.argmax((seg[:, 0] == seg[:, 1]) | (length <= 1e-12 * scale)))
            raise MeshError(path, f"segment {k} ({seg[k, 0]}, {seg[k, 1]}) has zero length")
        key = np.sort(seg, axis=1)
        uniq, counts = np.unique(key, axis=0, return_counts=True)
        if np.any(counts > 1):
            d = uniq[np.argmax(counts > 1)]
            raise MeshError(path, f"segment ({d[0]}, {d[1]}) appears more than once")
        degree = np.bincount(seg.ravel(), minlength=len(allp))
        if degree.max() >= 3:
            raise MeshError(path, f"strands branch at point {int(np.argmax(degree >= 3))} "
                                  f"({int(degree.max())} segments meet there); hair strands must be simple paths")
    if len(top.triangles):
        t = top.triangles
        area2 = np.linalg.norm(np.cross(allp[t[:, 1]] - allp[t[:, 0]], allp[t[:, 2]] - allp[t[:, 0]]), axis=1)
        if np.any(area2 <= 1e-12 * scale * scale):
            k = int(np.argmax(area2 <= 1e-12 * scale * scale))
            raise MeshError(path, f"triangle {k} {tuple(int(i) for i in t[k])} has zero area")
    if len(top.tetra):
        vol = signed_volumes(allp, top.tetra)
        if np.any(np.abs(vol) <= 1e-12 * scale**3):
            k = int(np.argmax(np.abs(vol) <= 1e-12 * scale**3))
            raise MeshError(path, f"tetrahedron {k} {tuple(int(i) for i in top.tetra[k])} has zero volume")
        inverted = vol < 0
        if inverted.any():
            top.tetra[inverted] = top.tetra[inverted][:, [0, 2, 1, 3]]
            top.notes.append(f"reoriented {int(inverted.sum())} inverted tetrahedra")
    return top


def load(path) -> Topology:
    """Read any mesh meshio reads (VTK files also through VTK's readers) as a Topology.

    Raises MeshError (file and problem in one line) for unreadable, unsupported or
    invalid meshes.
    """
    path = Path(path)
    if not path.exists():
        raise MeshError(path, "no such file")
    if not path.is_file():
        raise MeshError(path, "not a regular file")
    try:
        with open(path, "rb") as fh:
            fh.read(1)
    except OSError as exc:
        raise MeshError(path, f"cannot be read ({exc.strerror})") from None
    suffix = path.suffix.lower()
    suffixes = "".join(path.suffixes[-2:]).lower()
    known = set(_meshio().extension_to_filetypes) | VTK_SUFFIXES
    if suffix not in known and suffixes not in known:
        raise MeshError(path, f"unknown mesh file extension {suffix or '(none)'!r}; expected one of "
                              f"{', '.join(sorted(known))}")
    try:
        points, cells = _read_meshio(path)
    except MeshError as first:
        if suffix not in VTK_SUFFIXES:
            raise
        try:
            points, cells = _read_vtk(path)
        except MeshError as second:
            raise MeshError(path, f"{first.problem}; VTK: {second.problem}") from None
    return validate(_convert(path, _points3(path, points), cells))


def _points3(path, points) -> np.ndarray:
    """(n, 3) points from meshio's (n, 2 or more) ones; an empty file's points (meshio
    gives an empty 1-D array) become (0, 3), which validate refuses as a mesh with no
    points."""
    p = np.asarray(points, dtype=np.float64)
    if p.size == 0:
        return np.zeros((0, 3))
    if p.ndim != 2:
        raise MeshError(path, f"its points have shape {p.shape}, expected (n, 3)")
    if p.shape[1] >= 3:
        return p[:, :3]
    out = np.zeros((len(p), 3))
    out[:, :p.shape[1]] = p
    return out


def save(path, top: Topology, point_data: dict | None = None) -> None:
    """Write a Topology with meshio (cells: line, triangle, tetra); extra points are kept
    out (cells that use them are not written)."""
    meshio = _meshio()
    n = len(top.points)
    cells = [(kind, data) for kind, data in (("line", top.lines), ("triangle", top.triangles),
                                            ("tetra", top.tetra)) if len(data) and data.max() < n]
    meshio.write(str(path), meshio.Mesh(top.points, cells, point_data=point_data or {}))
