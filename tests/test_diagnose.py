"""The blow-up check: bounds, and jumps against the previous frame that no external work
explains (issue 15: a run at 509% strain and 4,500x the last frame's kinetic energy ended
`completed`); max_strain as the stretch of the mesh's edges, other roles' strains under
their own names (issue 18)."""

from pathlib import Path

import numpy as np
import pytest

from hairsim.diagnose import check, max_strain, strains
from hairsim.errors import SimulationDiverged
from hairsim.forces import Gravity, Springs
from hairsim.mesh import build_cloth, build_hair, build_particles
from hairsim.mesh.generators import cloth_grid
from hairsim.mesh.roles import roles_of
from hairsim.mesh.topology import Topology
from hairsim.scene import build
from hairsim.scene.assemble import assemble
from hairsim.state import State
from hairsim.system import System

G = 9.81
ROOT = Path(__file__).resolve().parents[1]


def _chain(stretch=1.0, speed=0.0):
    x = np.array([[0.0, 0, 0], [0.1 * stretch, 0, 0], [0.2 * stretch, 0, 0]])
    state = State(x, v=np.array([[0.0, 0, 0], [0, 0, speed], [0, 0, speed]]), mass=0.01)
    state.nail(0)
    springs = Springs(np.array([[0, 1], [1, 2]]), [0.1, 0.1], [100.0, 100.0], [0.0, 0.0])
    return System(state, [Gravity(np.array([0.0, 0.0, -G])), springs])


def _entry(system, strain):
    return {"kinetic": system.kinetic_energy(), "max_strain": strain}


def test_a_sane_frame_passes():
    system = _chain(1.01, 0.5)
    check(system, 5, 1e-3, None, previous={"kinetic": system.kinetic_energy() / 2, "max_strain": 0.01},
          frame_dt=1 / 30)


def test_strain_jump_stops_the_run():
    system = _chain(2.5)  # 150 % strain, was 1 %
    with pytest.raises(SimulationDiverged, match="strain jumped"):
        check(system, 5, 1e-3, None, previous={"kinetic": 0.0, "max_strain": 0.01}, frame_dt=1 / 30)


def test_kinetic_energy_jump_stops_the_run():
    system = _chain(1.0, 30.0)  # 30 m/s out of a frame that had 0.1 m/s
    slow = _chain(1.0, 0.1)
    with pytest.raises(SimulationDiverged, match="kinetic energy jumped"):
        check(system, 5, 1e-3, None, previous=_entry(slow, 0.0), frame_dt=1 / 30)


def test_falling_from_rest_is_explained():
    """A release: from rest to five frames of free fall's speed is not a jump."""
    system = _chain(1.0, G * 5 / 30)
    check(system, 5, 1e-3, None, previous={"kinetic": 0.0, "max_strain": 0.0}, frame_dt=1 / 30)


# -- max_strain is the stretch of the mesh's edges (issue 18) ---------------------------------
N = 7  # points per side of the test cloth: 6 x 6 square cells


def _rotate(v, axis, angle):
    axis = axis / np.linalg.norm(axis)
    return (v * np.cos(angle) + np.cross(axis, v) * np.sin(angle)
            + np.outer(v @ axis, axis) * (1 - np.cos(angle)))


def _fold(x, angle):
    """The square grid in the plane z = const folded by ``angle`` about its diagonal through
    the lowest corner: the points above the diagonal rotate about it, an isometry of every
    cell that the diagonal does not cross. The cells on the diagonal are split along it
    (cloth_grid), so only their crossing diagonals change length."""
    corner = x.min(axis=0)
    v = x - corner
    above = v[:, 1] - v[:, 0] > 1e-9 * np.abs(v).max()
    out = x.copy()
    out[above] = corner + _rotate(v[above], np.array([1.0, 1.0, 0.0]), angle)
    return out


def _rhombus(x, theta):
    """Every square cell sheared into a rhombus of the same sides: (u, v) -> (u + v sin, v cos)."""
    corner = x.min(axis=0)
    v = x - corner
    out = x.copy()
    out[:, 0] = corner[0] + v[:, 0] + v[:, 1] * np.sin(theta)
    out[:, 1] = corner[1] + v[:, 1] * np.cos(theta)
    return out


def _cloth_system():
    return assemble([build_cloth(cloth_grid(N, N, 0.3, 0.3))], gravity=(0, 0, 0)).system


def test_a_folded_cloth_is_not_stretched():
    """The demo reported 0.57-0.74 while its edges stretched 1.4%: folds shorten the
    diagonals of the cells they cross. A 120-degree fold brings each crossing diagonal's
    ends to sqrt(2) h cos(60) apart: 50% shorter, and no edge changes length."""
    system = _cloth_system()
    system.state.x[:] = _fold(system.state.x, np.radians(120.0))
    assert max_strain(system) < 1e-12
    per_role = strains(system)
    assert per_role["stretch"] < 1e-12
    assert per_role["shear"] == pytest.approx(0.5, rel=1e-9)


def test_a_sheared_cloth_is_not_stretched():
    """Square cells sheared 30 degrees into rhombi of the same sides: the diagonals become
    sqrt(2 +- 2 sin 30) h long (+22% and -29%), no edge changes length."""
    system = _cloth_system()
    system.state.x[:] = _rhombus(system.state.x, np.radians(30.0))
    assert max_strain(system) < 1e-12
    assert strains(system)["shear"] == pytest.approx(1 - np.sqrt(0.5), rel=1e-9)


def test_a_stretched_cloth_reports_its_stretch():
    system = _cloth_system()
    rest = system.state.x.copy()
    system.state.x[:, 0] *= 1.02  # 2% along x: the x sides by 2%, the y sides not at all
    assert max_strain(system) == pytest.approx(0.02, rel=1e-9)
    system.state.x[:] = 1.5 * rest  # 50% in every direction: every spring
    assert strains(system) == pytest.approx({"stretch": 0.5, "shear": 0.5}, rel=1e-9)


def test_the_demo_scene_built_small_reports_stretch_only(tmp_path):
    text = (ROOT / "scenes" / "demo.toml").read_text()
    assert "nx = 40, ny = 40" in text
    scene = tmp_path / "demo.toml"
    scene.write_text(text.replace("nx = 40, ny = 40", f"nx = {N}, ny = {N}"))
    system = build(scene).system
    rest = system.state.x.copy()
    system.state.x[:] = _fold(rest, np.radians(150.0))  # crossing diagonals 1 - cos(75) = 74% shorter
    assert max_strain(system) < 1e-12
    assert strains(system)["shear"] == pytest.approx(1 - np.cos(np.radians(75.0)), rel=1e-9)
    system.state.x[:] = rest
    system.state.x[:, 1] = rest[:, 1].min() + 1.014 * (rest[:, 1] - rest[:, 1].min())  # 1.4% along y
    assert max_strain(system) == pytest.approx(0.014, rel=1e-9)


def _strand(segments=5, d=0.01):
    return Topology(np.array([[d * i, 0.0, 0.0] for i in range(segments + 1)]),
                    lines=[[i, i + 1] for i in range(segments)])


def test_hair_frame_springs_are_not_stretch():
    """Each segment's virtual particle q_j sits D/2 from p_j (mesh/hair.py); moving q_0 a
    further D/10 away from p_0 strains the frame spring (q_0, p_0) by 20% and no segment."""
    d = 0.01
    body = build_hair(_strand(d=d), density=1e-5)
    system = assemble([body], gravity=(0, 0, 0)).system
    x = system.state.x
    q, p = body.n_written, 0
    assert np.linalg.norm(x[q] - x[p]) == pytest.approx(d / 2, rel=1e-12)
    x[q] += 0.1 * d * (x[q] - x[p]) / np.linalg.norm(x[q] - x[p])
    assert max_strain(system) < 1e-12
    assert strains(system)["frame"] == pytest.approx(0.2, rel=1e-9)
    x[q] += 6.0 * d * (x[q] - x[p]) / np.linalg.norm(x[q] - x[p])  # a frame spring at 13 times its rest length
    with pytest.raises(SimulationDiverged, match="frame spring strain"):
        check(system, 5, 1e-5, None, previous={"kinetic": 0.0, "max_strain": 0.0}, frame_dt=1 / 30)


def test_every_spring_keeps_its_role_through_assembly():
    """Two diagonals per rectangle cell are shear springs, two frame springs per hair
    segment, and explicit springs (like springs built by hand) are stretch springs."""
    cloth = build_cloth(cloth_grid(N, N, 0.3, 0.3))
    hair = build_hair(_strand(segments=5), density=1e-5)
    chain = build_particles([[0, 0, 0], [0, 0, -0.1], [0, 0, -0.2]], [[0, 1], [1, 2]])
    springs = [f for f in assemble([cloth, hair, chain]).system.forces if isinstance(f, Springs)]
    assert len(springs) == 1
    roles = roles_of(springs[0])
    cells = (N - 1) ** 2
    assert (roles == "shear").sum() == 2 * cells
    assert (roles == "frame").sum() == 2 * 5
    assert (roles == "stretch").sum() == 2 * N * (N - 1) + 5 + 2
    assert max_strain(_chain(1.5)) == pytest.approx(0.5, rel=1e-9)  # untagged springs stretch
