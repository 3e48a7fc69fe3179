"""A hexahedral volume writes its cells (issue 18): each hexahedron becomes 12 tetrahedra
around an added centre point, and the output VTUs held N points and 0 cells (the centres
were not written, so every tetrahedron was dropped) which meshio could not read back."""

from __future__ import annotations

import itertools

import meshio
import numpy as np
import pytest

from hairsim import output
from hairsim.scene import build

SIZE = np.array([0.2, 0.2, 0.1])  # the box, 2 x 2 x 1 hexahedra: 0.004 m^3
CELLS = (2, 2, 1)


def _hex_box(path):
    """A box of 2 x 2 x 1 hexahedra in VTK's order (bottom face counterclockwise, then top)."""
    n = [c + 1 for c in CELLS]
    index = lambda i, j, k: (k * n[1] + j) * n[0] + i
    points = np.array([[i, j, k] for k in range(n[2]) for j in range(n[1]) for i in range(n[0])], float)
    points *= SIZE / np.array(CELLS)
    hexes = [[index(i, j, k), index(i + 1, j, k), index(i + 1, j + 1, k), index(i, j + 1, k),
              index(i, j, k + 1), index(i + 1, j, k + 1), index(i + 1, j + 1, k + 1), index(i, j + 1, k + 1)]
             for i, j, k in itertools.product(*[range(c) for c in CELLS])]
    meshio.write(str(path), meshio.Mesh(points, [("hexahedron", np.array(hexes))]))
    return len(points), len(hexes)


def _volumes(points, tets):
    a, b, c, d = (points[tets[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


@pytest.mark.parametrize("suffix", [".vtk", ".vtu"])
def test_a_hexahedral_volume_writes_tetrahedra_that_fill_it(tmp_path, suffix):
    n_points, n_hexes = _hex_box(tmp_path / f"box{suffix}")
    scene_file = tmp_path / "box.toml"
    scene_file.write_text(f'[simulation]\nduration = 0.1\n\n[[object]]\nname = "box"\nkind = "volume"\n'
                          f'mesh = "box{suffix}"\n')
    scene = build(scene_file)
    s = scene.system.state
    idx = scene.output_indices()
    data = output.vtu_bytes(s.x[idx], s.v[idx], scene.object_ids(), scene.output_cells())
    (tmp_path / "frame.vtu").write_bytes(data)
    back = meshio.read(tmp_path / "frame.vtu")  # raised "Inconsistent data!" with 0 cells
    tets = back.cells_dict["tetra"]
    assert len(back.points) == n_points + n_hexes  # the mesh's points, then one centre per hexahedron
    np.testing.assert_array_equal(back.points[:n_points], meshio.read(tmp_path / f"box{suffix}").points)
    assert len(tets) == 12 * n_hexes and tets.max() < len(back.points)
    vol = _volumes(back.points, tets)
    assert np.all(vol > 0)
    assert vol.sum() == pytest.approx(np.prod(SIZE), rel=1e-12)
    assert len(np.unique(tets[tets >= n_points])) == n_hexes  # every centre is a corner
