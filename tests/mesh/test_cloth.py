"""Cloth means its moduli: a clamped strip converges to Euler-Bernoulli and to the
elastica with B its bending rigidity; the triangulation does not show (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

from hairsim.mesh import build_cloth
from hairsim.mesh import generators as gen
from hairsim.scene.assemble import assemble
from hairsim.statics import settle
from tests.mesh.beams import elastica_tip, euler_bernoulli_tip

L, W, RHO, G = 0.2, 0.05, 0.15, 9.81


def strip_tip(nx, bend):
    """Settled mean tip (x, z) of a strip clamped along its short edge at x = 0: the grid
    runs one spacing behind the clamp, and the two columns x = -h and x = 0 are nailed."""
    h = L / nx
    ny = max(2, round(nx * W / L))
    top = gen.cloth_grid(nx + 2, ny + 1, L + h, W)
    top.points[:, 0] -= h
    body = build_cloth(top, density=RHO, bending_stiffness=bend, air_drag=0.0)
    body.nailed = np.flatnonzero(top.points[:, 0] < 0.5 * h).astype(np.int64)
    system = assemble([body]).system
    result = settle(system)
    assert result.converged, result
    x = system.state.x
    tip = np.abs(top.points[:, 0] - L) < 1e-9
    return x[tip][:, [0, 2]].mean(axis=0)


@pytest.mark.slow
def test_small_droop_converges_to_euler_bernoulli():
    bend = 0.05
    ref = euler_bernoulli_tip(RHO * G, L, bend)
    ratios = {n: -strip_tip(n, bend)[1] / ref for n in (16, 32, 64)}
    assert abs(ratios[64] - 1) < 0.05, ratios
    assert max(ratios.values()) / min(ratios.values()) - 1 < 0.05, ratios  # 16, 32 and 64 agree
    # the clamp is second order: a first-order one (held half a spacing behind x = 0)
    # droops (1 + h / 2L)^4 ~ 1 + 2 h / L too far, 12.5 % at nx = 16
    assert abs(ratios[16] - 1) < 0.02, ratios


def test_a_strip_held_two_rows_deep_is_clamped_and_one_row_deep_hinged():
    top = gen.cloth_grid(5, 3, 0.4, 0.2)  # 5 x 3 points, spacing 0.1
    body = build_cloth(top, density=RHO, bending_stiffness=0.05, air_drag=0.0)
    ks = body.altitude.ks
    column = np.round(top.points[:, 0] / 0.1).astype(int)
    centre, p, q = body.bend_stencil.T
    along_x = (centre >= 0) & (top.points[np.maximum(p, 0), 1] == top.points[np.maximum(q, 0), 1])
    body.nailed = np.flatnonzero(column == 0)
    assert np.array_equal(body.clamped_altitude().ks, ks)  # a hinge: no sample sits on a held edge
    body.nailed = np.flatnonzero(column <= 1)
    doubled = body.clamped_altitude().ks / ks
    edge = along_x & (column[np.maximum(centre, 0)] == 1)
    assert edge.sum() == 4  # column 1 has two sides across x, sampled at both ends
    assert np.allclose(doubled[edge], 2.0) and np.allclose(doubled[~edge], 1.0)


def test_doubling_the_bending_rigidity_halves_the_droop():
    a, b = -strip_tip(16, 0.05)[1], -strip_tip(16, 0.1)[1]
    assert abs(a / b - 2) < 0.1


@pytest.mark.slow
def test_large_deflection_follows_the_elastica():
    ref = elastica_tip(RHO * G, L, 1e-4)
    for n in (16, 32):
        tip = strip_tip(n, 1e-4)
        assert np.linalg.norm(tip - ref) < 0.05 * L, (n, tip, ref)


def hanging_sheet(mirror):
    """A 0.3 m square sheet hung from its top edge in the xz-plane, settled: (sag of the
    bottom edge's centre, its sideways shift)."""
    top = gen.cloth_grid(13, 13, 0.3, 0.3)
    if mirror:
        top.points[:, 0] = 0.3 - top.points[:, 0]  # the same grid, its diagonals the other way
    top.points = top.points[:, [0, 2, 1]]  # hang in the xz-plane, top edge at z = 0.3
    body = build_cloth(top, density=RHO, stretch_stiffness=20.0, shear_stiffness=1.0, bending_stiffness=1e-6,
                       air_drag=0.0)
    body.nailed = np.flatnonzero(np.abs(top.points[:, 2] - 0.3) < 1e-9).astype(np.int64)
    system = assemble([body]).system
    assert settle(system).converged
    bottom = np.flatnonzero((np.abs(top.points[:, 2]) < 1e-9) & (np.abs(top.points[:, 0] - 0.15) < 1e-9))[0]
    moved = system.state.x[bottom] - top.points[bottom]
    return -moved[2], moved[0]


def test_the_triangulation_does_not_show_in_a_hanging_sheet():
    sag, side = hanging_sheet(False)
    sag_m, side_m = hanging_sheet(True)
    assert sag > 1e-3  # it does sag (a soft membrane: 20 N/m)
    assert abs(sag / sag_m - 1) < 0.02
    assert abs(side) < 0.02 * sag and abs(side_m) < 0.02 * sag
    assert abs(side) < 1e-9 * sag  # rectangle constants and masses: the network is mirror-symmetric
