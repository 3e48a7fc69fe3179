"""The block-banded Cholesky preconditioner of the implicit integrators."""

import numpy as np
import pytest

from hairsim.scene.assemble import assemble
from hairsim.collide import Plane
from hairsim.integrators import ImplicitEuler, Selle
from hairsim.linalg.band import DIRECT_BUDGET, MAX_BAND, band_ordering
from hairsim.mesh import build_cloth, build_hair, validate
from hairsim.mesh.generators import cloth_grid, helix_strands, straight_strands

H = 1 / 60


def test_reverse_cuthill_mckee_finds_the_chain_in_a_shuffled_numbering():
    rng = np.random.default_rng(3)
    n = 200
    label = rng.permutation(n)
    pairs = np.stack([label[:-1], label[1:]], 1)  # a chain, numbered at random
    perm, iperm, band, complete, chunks = band_ordering(n, pairs)
    assert sorted(perm) == list(range(n)) and np.array_equal(perm[iperm], np.arange(n))
    assert band == 1 and complete
    assert chunks.tolist() == [0, n]  # one connected chain: one chunk


def _pairs(asm):
    s = asm.system
    springs = next(f for f in s.forces if hasattr(f, "idx") and f.idx.ndim == 2 and f.idx.shape[1] == 2)
    alt = [f.idx for f in s.forces if hasattr(f, "idx") and f.idx.ndim == 2 and f.idx.shape[1] == 4]
    out = [springs.idx] + [a[:, [p, q]] for a in alt for p in range(4) for q in range(p)]
    return np.concatenate(out)


def test_hair_with_virtual_particles_fits_in_the_band_and_cloth_does_not():
    hair = assemble([build_hair(validate(straight_strands([[0, 0, 0], [1, 0, 0]], direction=(0, 0, 1),
                                                          length=0.3, segments=20)))])
    assert hair.system.state.n > 42  # the virtual particles are there
    _, iperm, band, complete, chunks = band_ordering(hair.system.state.n, _pairs(hair))
    assert complete and band <= MAX_BAND
    assert len(chunks) == 3  # two strands, two independent chunks
    new = iperm[_pairs(hair)]
    for lo, hi in zip(chunks[:-1], chunks[1:]):  # no coupling crosses a chunk boundary
        inside = (new >= lo) & (new < hi)
        assert np.all(inside[:, 0] == inside[:, 1])
    small = assemble([build_cloth(validate(cloth_grid(16, 16, 1.0, 1.0)))])
    _, _, band, complete, _ = band_ordering(small.system.state.n, _pairs(small))
    assert complete and band > MAX_BAND  # within the direct budget: the whole band, an exact factor
    n = small.system.state.n
    assert n * band**2 <= DIRECT_BUDGET
    cloth = assemble([build_cloth(validate(cloth_grid(128, 128, 1.0, 1.0)))])
    _, _, band, complete, _ = band_ordering(cloth.system.state.n, _pairs(cloth))
    assert not complete and band == MAX_BAND


def _hair(stiff=1.0):
    roots = [[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]]
    body = build_hair(validate(helix_strands(roots, length=0.3, segments=31, radius=0.01)), density=1e-3,
                      stretch_stiffness=50.0 * stiff, bending_stiffness=1e-5 * stiff, twist_stiffness=1e-5 * stiff)
    return assemble([body], drag=1e-4)


@pytest.mark.parametrize("cls", [ImplicitEuler, Selle])
def test_band_factor_is_the_exact_inverse_on_hair(cls):
    """An exact preconditioner makes CG converge in one iteration, to any tolerance."""
    asm = _hair(stiff=100.0)
    integ = cls(1e-12, 500, "band")
    for _ in range(10):
        asm.system.advance(H, H, integ)
        cg, newton = asm.system.stats[0], asm.system.stats[3]
        assert cg <= (2 * newton if cls is ImplicitEuler else 4)  # one CG iteration per solve (two at rounding)
    ref = _hair(stiff=100.0)
    jac = cls(1e-12, 5000, "jacobi")
    for _ in range(10):
        ref.system.advance(H, H, jac)
    assert ref.system.stats[0] > 50  # the problem is hard for Jacobi
    np.testing.assert_allclose(asm.system.state.x, ref.system.state.x, rtol=0, atol=1e-9)


@pytest.mark.parametrize("cls", [ImplicitEuler, Selle])
def test_band_factor_stays_exact_with_contacts(cls):
    """Strand tips come to rest on a tilted plane with friction: the contacts' constrained
    directions enter the factor (S A S + I - S), so CG still converges in one iteration per
    solve to 1e-12 (two at rounding), as without contacts (hair resting on the head took
    30-70 per substep before)."""
    asm = _hair()
    tilt, z = np.radians(10.0), -0.29
    normal = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    asm.system.colliders.append(Plane(point=(0.0, 0.0, z), normal=tuple(normal), friction=0.3))
    asm.system.forces_changed()
    integ = cls(1e-12, 2, "band")
    touching = 0
    for _ in range(20):
        asm.system.advance(H, H, integ)
        cg, capped, newton = asm.system.stats[0], asm.system.stats[2], asm.system.stats[3]
        if cls is Selle:
            assert capped == 0  # every solve reached 1e-12 within two iterations
        else:
            assert cg <= 2 * newton + 10  # one per Newton iteration (a few more at rounding)
        height = (asm.system.state.x[: asm.n_written] - (0.0, 0.0, z)) @ normal
        assert height.min() > -1e-9
        touching = max(touching, (height < 1e-3).sum())
    assert touching >= 3  # the three tips rest on the plane


def test_band_and_jacobi_reach_the_same_cloth_solution():
    """On a small cloth the band is the whole matrix (within the direct budget): CG with
    it reaches the same solution as with Jacobi."""
    finals = []
    for pre in ("band", "jacobi"):
        body = build_cloth(validate(cloth_grid(12, 12, 1.0, 1.0)), density=0.15, stretch_stiffness=2000.0)
        body.nailed = np.array([0, 11])
        asm = assemble([body])
        integ = ImplicitEuler(1e-12, 2000, pre)
        for _ in range(5):
            asm.system.advance(H, H, integ)
        finals.append(asm.system.state.x.copy())
    np.testing.assert_allclose(finals[0], finals[1], rtol=0, atol=1e-9)


def test_auto_picks_the_band_where_it_is_exact_and_jacobi_beyond_the_budget():
    integ = ImplicitEuler()
    asm = _hair()
    asm.system.advance(H, H, integ)
    assert asm.system.last_params.plan.use_band and asm.system.last_params.plan.exact
    for n, band in ((32, True), (128, False)):
        cloth = assemble([build_cloth(validate(cloth_grid(n, n, 1.0, 1.0)))]).system
        plan = integ.pack(cloth.packed, cloth.state.n).plan
        assert plan.use_band == band and plan.exact == band


def test_unknown_preconditioner_is_refused():
    with pytest.raises(ValueError, match="preconditioner"):
        ImplicitEuler(preconditioner="ilu")
