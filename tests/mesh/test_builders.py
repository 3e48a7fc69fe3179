"""Builders: closed-form spring counts, exact rest lengths and masses, physical checks."""

import numpy as np
import pytest

from hairsim.scene.assemble import assemble
from hairsim.mesh import build_cloth, build_hair, build_particles, build_volume, validate
from hairsim.mesh.generators import cloth_grid, helix_strands, straight_strands, tet_box
from hairsim.stability import estimate_dt


# -- hair ----------------------------------------------------------------------------
@pytest.mark.parametrize("n", [4, 7, 20])
@pytest.mark.parametrize("clamp", [True, False])
def test_strand_counts(n, clamp):
    # one frame particle per segment, plus a nailed ghost segment and its frame when clamped;
    # two frame springs per segment; three altitude terms (two bending, one twist) per joint
    s = n - 1
    for top in (straight_strands([[0, 0, 0]], segments=s), helix_strands([[0, 0, 0]], segments=s, radius=0.02, turns=2)):
        body = build_hair(validate(top), clamp_root=clamp)
        assert body.counts() == {"particles": n, "virtual": s + 2 * clamp, "stretch springs": s,
                                 "frame springs": 2 * s, "altitude springs": 3 * (s - 1 + clamp)}


def test_hair_mass_and_rest_lengths_are_exact():
    length, segments, density = 0.3, 12, 2e-3
    for top in (straight_strands([[0, 0, 0], [1, 0, 0]], length=length, segments=segments),
                helix_strands([[0, 0, 0]], length=length, segments=segments)):
        top = validate(top)
        body = build_hair(top, density=density)
        seg = np.linalg.norm(top.points[top.lines[:, 1]] - top.points[top.lines[:, 0]], axis=1)
        assert _strand_mass(body) == pytest.approx(density * seg.sum(), rel=1e-14)
        np.testing.assert_allclose(np.sort(body.springs["stretch"].rest), np.sort(seg), rtol=1e-14)
    body = build_hair(validate(straight_strands([[0, 0, 0]], length=length, segments=segments)), mass=0.01)
    assert _strand_mass(body) == pytest.approx(0.01, rel=1e-14)


def _strand_mass(body):
    """Mass of the strand: written and frame particles, not the clamps' nailed ghosts."""
    ghost = np.zeros(body.n, bool)
    ghost[body.nailed[body.nailed >= body.n_written]] = True
    return body.mass[~ghost].sum()


def test_stiffness_follows_the_moduli_and_the_rest_length():
    body = build_hair(validate(straight_strands([[0, 0, 0]], length=0.2, segments=10)), stretch_stiffness=40.0,
                      damping=1e-3)
    s = body.springs["stretch"]
    np.testing.assert_allclose(s.ks * s.rest, 40.0)  # ks = EA / D
    np.testing.assert_allclose(s.kd, 1e-3 * s.ks)  # Rayleigh: kd = beta ks


def test_radius_and_youngs_modulus_derive_the_rod():
    from hairsim.mesh.material import rod_moduli

    ea, ei, gj, rho = rod_moduli(dict(youngs_modulus=3.9e9, shear_modulus=1.5e9, radius=40e-6, density=1320.0))
    assert ea == pytest.approx(19.60, rel=1e-3) and ei == pytest.approx(7.841e-9, rel=1e-3)
    assert gj == pytest.approx(6.032e-9, rel=1e-3) and rho == pytest.approx(6.635e-6, rel=1e-3)


@pytest.mark.parametrize("root, first", [("lowest", 0), ("highest", 5), ("top", 5), ("bottom", 0)])
def test_root_choice_orders_strands(root, first):
    top = validate(straight_strands([[0, 0, 0]], direction=(0, 0, 1), length=1.0, segments=5))
    body = build_hair(top, root=root)
    assert body.strands[0][0] == first
    assert first in body.nailed


def test_virtual_particles_are_not_written_and_roots_are_clamped():
    body = build_hair(validate(straight_strands([[0, 0, 0]], segments=5)))
    assert body.n_written == 6 and body.n == 13
    assert body.cells["line"].max() < body.n_written
    assert set(body.nailed.tolist()) == {0, 11, 12}  # root, ghost particle and the ghost's frame


# -- cloth ---------------------------------------------------------------------------
@pytest.mark.parametrize("nx, ny", [(2, 2), (5, 4), (9, 13)])
def test_cloth_grid_counts(nx, ny):
    body = build_cloth(validate(cloth_grid(nx, ny)))
    cells = (nx - 1) * (ny - 1)
    springs = (nx - 1) * ny + nx * (ny - 1) + 2 * cells  # sides and both diagonals
    stencils = 2 * ((nx - 2) * (ny - 1) + (nx - 1) * (ny - 2))  # two per side shared by two cells
    assert body.counts() == {"particles": nx * ny, "virtual": 0, "stretch springs": springs,
                             "altitude springs": stencils + cells}


def test_cloth_rest_lengths_and_mass_are_exact():
    nx, ny, w, h, rho = 6, 4, 1.5, 0.9, 0.2
    body = build_cloth(validate(cloth_grid(nx, ny, w, h)), density=rho)
    assert body.mass.sum() == pytest.approx(rho * w * h, rel=1e-13)
    dx, dy = w / (nx - 1), h / (ny - 1)
    lengths = set(np.round(body.springs["stretch"].rest, 12))
    assert lengths == set(np.round([dx, dy, np.hypot(dx, dy)], 12))


def test_cloth_non_manifold_edge_builds_without_a_hinge():
    from hairsim.mesh import Topology

    pts = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]]
    body = build_cloth(validate(Topology(pts, triangles=[[0, 1, 2], [0, 1, 3], [0, 1, 4]])))
    assert body.springs["stretch"].m == 7 and body.altitude is None


# -- volume --------------------------------------------------------------------------
@pytest.mark.parametrize("k", [1, 2, 3])
def test_box_counts(k):
    body = build_volume(validate(tet_box(k)))
    edges = 3 * k * (k + 1) ** 2 + 3 * k * k * (k + 1) + k**3
    assert body.counts() == {"particles": (k + 1) ** 3, "virtual": 0, "stretch springs": edges,
                             "altitude springs": 7 * 6 * k**3}


def test_volume_mass_is_density_times_volume():
    body = build_volume(validate(tet_box(3, size=(0.5, 0.4, 0.3))), density=900.0)
    assert body.mass.sum() == pytest.approx(900.0 * 0.5 * 0.4 * 0.3, rel=1e-13)


def test_flattened_box_recovers_positive_volume():
    from hairsim.mesh.io import signed_volumes

    top = validate(tet_box(2, size=(0.1, 0.1, 0.1)))
    body = build_volume(top, density=1000.0, youngs_modulus=5e5, damping=2e-3)
    asm = assemble([body], gravity=(0, 0, 0))
    asm.system.state.x[:, 2] *= 0.02  # squash to 2% of its height
    dt = estimate_dt(asm.system, "symplectic_euler")
    for _ in range(30):
        asm.system.advance(1 / 30, dt, "symplectic_euler")
    vol = signed_volumes(asm.system.state.x, top.tetra)
    assert np.all(vol > 0)
    assert vol.sum() == pytest.approx(0.1**3, rel=0.05)


# -- particles -----------------------------------------------------------------------
def test_particles_builder_and_errors():
    body = build_particles([[0, 0, 0], [1, 0, 0], [3, 0, 0]], [[0, 1], [1, 2]], ks=10.0, kd=0.5, mass=[1, 2, 3])
    np.testing.assert_allclose(body.springs["explicit"].rest, [1.0, 2.0])
    assert body.mass.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="spring indices"):
        build_particles([[0, 0, 0]], [[0, 1]])
    with pytest.raises(ValueError, match="rest has 1 values for 2 springs"):
        build_particles([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1], [1, 2]], rest=[1.0])


def test_assembly_puts_written_particles_first():
    hair = build_hair(validate(straight_strands([[0, 0, 0]], segments=3)))
    cloth = build_cloth(validate(cloth_grid(3, 3)))
    asm = assemble([hair, cloth])
    assert asm.n_written == 4 + 9
    assert asm.system.state.n == 4 + 9 + 5  # 3 frame particles, a ghost and its frame
    np.testing.assert_array_equal(asm.system.state.x[4:13], cloth.x)
    np.testing.assert_array_equal(asm.system.state.x[13:], hair.x[4:])  # virtual particles last
    assert asm.global_index(0, [0, 4]).tolist() == [0, 13]


def test_strands_grow_from_a_shipped_surface_mesh_along_its_normals():
    from pathlib import Path

    from hairsim.mesh import load
    from hairsim.mesh.generators import strands_on_surface

    surface = load(Path(__import__("pyvista").examples.__file__).parent / "sphere.ply")
    top = validate(strands_on_surface(surface, length=0.1, segments=5, every=10))
    roots = top.points[::6]
    tips = top.points[5::6]
    center = surface.points.mean(axis=0)
    # every strand leaves the sphere radially outward, by its length
    radial = (roots - center) / np.linalg.norm(roots - center, axis=1)[:, None]
    along = np.einsum("ij,ij->i", tips - roots, radial)
    np.testing.assert_allclose(along, 0.1, rtol=0.02)
    body = build_hair(top)
    assert body.n_written == len(np.unique(surface.triangles)[::10]) * 6


def test_default_cloth_with_1cm_edges_is_stable_under_symplectic_euler_at_1e_5():
    body = build_cloth(validate(cloth_grid(101, 101, 1.0, 1.0)))  # default material
    asm = assemble([body])
    assert estimate_dt(asm.system, "symplectic_euler", safety=1.0) > 1e-5
