"""Loading meshes: conversions, real files, round trips, and one test per bad input."""

import os
from pathlib import Path

import meshio
import numpy as np
import pytest

from hairsim.errors import MeshError
from hairsim.mesh import Topology, load, save
from hairsim.mesh.io import signed_volumes

PYVISTA_EXAMPLES = Path(__import__("pyvista").examples.__file__).parent


def write(tmp_path, name, points, cells):
    path = tmp_path / name
    meshio.write(str(path), meshio.Mesh(np.asarray(points, dtype=float), cells))
    return path


def legacy_polydata(tmp_path, name, body):
    path = tmp_path / name
    path.write_text("# vtk DataFile Version 3.0\nhairsim test\nASCII\nDATASET POLYDATA\n" + body)
    return path


TET = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]


# -- conversions ------------------------------------------------------------------
def test_quads_become_two_triangles_each(tmp_path):
    pts = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0]]
    top = load(write(tmp_path, "q.vtu", pts, [("quad", [[0, 1, 2, 3], [1, 4, 5, 2]])]))
    assert len(top.triangles) == 4
    area = 0.5 * np.linalg.norm(np.cross(top.points[top.triangles[:, 1]] - top.points[top.triangles[:, 0]],
                                         top.points[top.triangles[:, 2]] - top.points[top.triangles[:, 0]]), axis=1)
    assert area.sum() == pytest.approx(2.0)


def test_hexahedra_split_consistently_and_fill_their_volume():
    top = load(PYVISTA_EXAMPLES / "hexbeam.vtk")  # 40 hexahedra shipped with pyvista
    assert len(top.tetra) == 12 * 40 and len(top.extra_points) == 40
    vol = signed_volumes(top.all_points, top.tetra)
    assert np.all(vol > 0)
    # every interior triangle of the split is shared by exactly two tetrahedra, boundary
    # ones by one: a consistent (conforming) tetrahedralisation
    faces = np.sort(np.concatenate([top.tetra[:, [0, 1, 2]], top.tetra[:, [0, 1, 3]], top.tetra[:, [0, 2, 3]],
                                    top.tetra[:, [1, 2, 3]]]), axis=1)
    _, counts = np.unique(faces, axis=0, return_counts=True)
    assert set(counts) <= {1, 2}
    import pyvista

    assert vol.sum() == pytest.approx(pyvista.read(PYVISTA_EXAMPLES / "hexbeam.vtk").volume, rel=1e-12)


def test_vtk_polylines_become_segments_and_no_strand_is_lost(tmp_path):
    # legacy POLYDATA: meshio 5.3 exits on it; the VTK reader takes over
    body = ("POINTS 7 float\n0 0 0 0 0 -1 0 0 -2 0 0 -3 0 0 -4 1 0 0 1 0 -1\n"
            "LINES 2 9\n5 0 1 2 3 4\n2 5 6\n")
    top = load(legacy_polydata(tmp_path, "hair.vtk", body))
    assert len(top.lines) == 5
    assert {tuple(s) for s in top.lines} == {(0, 1), (1, 2), (2, 3), (3, 4), (5, 6)}


def test_inverted_tetrahedra_are_reoriented_with_one_note(tmp_path):
    top = load(write(tmp_path, "inv.vtu", TET + [[1, 1, 1]], [("tetra", [[0, 2, 1, 3], [1, 2, 3, 4]])]))
    assert np.all(signed_volumes(top.points, top.tetra) > 0)
    assert top.notes == ["reoriented 1 inverted tetrahedra"]


def test_round_trip_gives_the_same_topology(tmp_path):
    from hairsim.mesh.generators import cloth_grid, tet_box, straight_strands

    for top, name in ((cloth_grid(4, 3), "c.vtu"), (tet_box(2), "t.vtu"), (straight_strands([[0, 0, 0]]), "h.vtu"),
                      (cloth_grid(3, 3), "c.ply"), (cloth_grid(3, 3), "c.obj")):
        path = tmp_path / name
        save(path, top)
        back = load(path)
        np.testing.assert_allclose(back.points, top.points, atol=1e-6)
        for kind in ("lines", "triangles", "tetra"):
            np.testing.assert_array_equal(getattr(back, kind), getattr(top, kind))


# -- real meshes shipped with installed packages ----------------------------------------
def test_shipped_triangle_mesh_simulates_as_cloth():
    from hairsim.scene.assemble import assemble
    from hairsim.mesh import build_cloth

    top = load(PYVISTA_EXAMPLES / "sphere.ply")
    assert len(top.triangles) == 840
    asm = assemble([build_cloth(top, density=0.1)])
    for _ in range(3):
        asm.system.advance(1 / 60, 2e-4, "symplectic_euler")
    assert np.all(np.isfinite(asm.system.state.x))
    assert asm.system.state.x[:, 2].mean() < top.points[:, 2].mean()  # it falls


def test_shipped_surface_tetrahedralised_simulates_as_volume(tmp_path):
    import pyvista

    from hairsim.scene.assemble import assemble
    from hairsim.mesh import build_volume

    grid = pyvista.read(PYVISTA_EXAMPLES / "nut.ply").delaunay_3d()
    path = tmp_path / "nut.vtu"
    grid.save(path)  # VTK 9 writes vtktypeint64 fields that meshio 5.3 may not read
    top = load(path)
    assert len(top.tetra) == grid.n_cells
    body = build_volume(top, density=10.0)
    asm = assemble([body], gravity=(0, 0, -9.81))
    dt = 1e-4
    for _ in range(3):
        asm.system.advance(1 / 120, dt, "symplectic_euler")
    assert np.all(np.isfinite(asm.system.state.x))


# -- bad input: one test each --------------------------------------------------------
def expect(path, match):
    with pytest.raises(MeshError, match=match) as info:
        load(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def test_missing_file(tmp_path):
    expect(tmp_path / "nope.vtu", "no such file")


def test_directory_is_not_a_mesh(tmp_path):
    d = tmp_path / "dir.vtu"
    d.mkdir()
    expect(d, "not a regular file")


def test_unknown_extension(tmp_path):
    p = tmp_path / "mesh.banana"
    p.write_text("1 2 3")
    expect(p, "unknown mesh file extension '.banana'")


def test_unreadable_content(tmp_path):
    p = tmp_path / "garbage.ply"
    p.write_bytes(b"\x00\x01 this is not a mesh")
    expect(p, "meshio could not read it")


def test_legacy_polydata_that_nothing_can_read(tmp_path):
    p = legacy_polydata(tmp_path, "bad.vtk", "POINTS 2 float\n0 0\n")
    msg = expect(p, "meshio could not read it")
    assert "VTK" in msg


def test_no_cells(tmp_path):
    expect(write(tmp_path, "pts.vtu", TET, []), "no line, triangle or tetrahedron cells")


def test_nan_coordinates(tmp_path):
    pts = np.array(TET)
    pts[2, 1] = np.nan
    expect(write(tmp_path, "nan.vtu", pts, [("tetra", [[0, 1, 2, 3]])]), "point 2 has a NaN")


def test_out_of_range_index(tmp_path):
    expect(write(tmp_path, "oor.vtu", TET, [("triangle", [[0, 1, 7]])]), "refers to point 7")


def test_duplicate_edge(tmp_path):
    expect(write(tmp_path, "dup.vtu", TET, [("line", [[0, 1], [1, 0]])]), r"segment \(0, 1\) appears more than once")


def test_zero_length_edge(tmp_path):
    pts = [[0.0, 0, 0], [0, 0, 0], [1, 0, 0]]
    expect(write(tmp_path, "zl.vtu", pts, [("line", [[0, 1], [1, 2]])]), "zero length")


def test_zero_area_triangle(tmp_path):
    pts = [[0.0, 0, 0], [1, 0, 0], [2, 0, 0]]
    expect(write(tmp_path, "za.vtu", pts, [("triangle", [[0, 1, 2]])]), "triangle 0 .* zero area")


def test_zero_volume_tetrahedron(tmp_path):
    pts = [[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    expect(write(tmp_path, "zv.vtu", pts, [("tetra", [[0, 1, 2, 3]])]), "zero volume")


def test_branching_strand(tmp_path):
    pts = [[0.0, 0, 0], [0, 0, -1], [1, 0, -2], [-1, 0, -2]]
    expect(write(tmp_path, "br.vtu", pts, [("line", [[0, 1], [1, 2], [1, 3]])]), "branch at point 1")


def test_unsupported_cell_type_lists_the_supported_ones(tmp_path):
    pts = TET + [[1, 1, 1], [2, 2, 2]]
    msg = expect(write(tmp_path, "wedge.vtu", pts, [("wedge", [[0, 1, 2, 3, 4, 5]])]), "unsupported cell type 'wedge'")
    assert "tetra" in msg and "triangle" in msg
