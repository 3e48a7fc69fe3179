"""Soft volumes mean Young's modulus: a clamped tetrahedral beam droops as Euler-Bernoulli
says, the same at two resolutions (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

from hairsim.mesh import build_volume
from hairsim.mesh import generators as gen
from hairsim.scene.assemble import assemble
from hairsim.statics import settle

L, H, E, RHO, G = 0.2, 0.04, 1e6, 1000.0, 9.81


def beam_droop(cells, poisson=0.3):
    """Settled mean droop of the free end of a beam clamped at x = 0."""
    kx, ky, kz = cells
    top = gen.tet_box((kx, ky, kz), (L, H, H))
    body = build_volume(top, density=RHO, youngs_modulus=E, poisson=poisson)
    body.nailed = np.flatnonzero(top.points[:, 0] < 1e-9).astype(np.int64)
    system = assemble([body]).system
    assert settle(system).converged
    tip = np.abs(top.points[:, 0] - L) < 1e-9
    return -(system.state.x[tip, 2] - top.points[tip, 2]).mean()


def euler_bernoulli():
    w = RHO * G * H * H
    return w * L ** 4 / (8 * E * H ** 4 / 12)


@pytest.mark.slow
def test_cantilever_beam_droops_as_euler_bernoulli_at_two_resolutions():
    ref = euler_bernoulli()
    a, b = beam_droop((30, 6, 6)) / ref, beam_droop((40, 8, 8)) / ref
    assert abs(a - 1) < 0.15 and abs(b - 1) < 0.15, (a, b)
    assert abs(a / b - 1) < 0.10, (a, b)
