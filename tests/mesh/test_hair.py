"""Hair strands mean their moduli: a cantilever strand converges to Euler-Bernoulli and
to the elastica under refinement (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

from hairsim.mesh import build_hair
from hairsim.mesh import generators as gen
from hairsim.scene.assemble import assemble
from hairsim.statics import settle
from tests.mesh.beams import elastica_tip, euler_bernoulli_tip

L, RHO, G = 0.2, 1e-3, 9.81


def cantilever_tip(segments, ei, ea=50.0):
    """Settled tip (x, z) of a horizontal strand clamped at the origin."""
    top = gen.straight_strands([[0.0, 0.0, 0.0]], (1.0, 0.0, 0.0), L, segments)
    body = build_hair(top, density=RHO, stretch_stiffness=ea, bending_stiffness=ei, twist_stiffness=ei / 1.3,
                      air_drag=0.0)
    system = assemble([body]).system
    result = settle(system)
    assert result.converged, result
    return system.state.x[body.strands[0][-1]][[0, 2]]


@pytest.mark.slow
def test_small_droop_converges_to_euler_bernoulli():
    ei = 1e-3
    ref = euler_bernoulli_tip(RHO * G, L, ei)
    ratios = {n: -cantilever_tip(n, ei)[1] / ref for n in (10, 20, 40, 80)}
    assert abs(ratios[80] - 1) < 0.05, ratios
    for n in (20, 40):
        assert abs(ratios[n] / ratios[80] - 1) < 0.05, ratios
    errors = [abs(ratios[n] - 1) for n in (10, 20, 40)]
    assert errors[0] > errors[1] > errors[2], ratios  # converging, not just close


def test_doubling_the_bending_stiffness_halves_the_droop():
    a, b = -cantilever_tip(20, 1e-3)[1], -cantilever_tip(20, 2e-3)[1]
    assert abs(a / b - 2) < 0.1  # within 5% of halving


@pytest.mark.slow
def test_large_deflection_follows_the_elastica():
    ref = elastica_tip(RHO * G, L, 1e-5)
    assert -ref[1] > 0.5 * L  # truly large: the tip hangs more than half the length
    for n in (20, 40):
        tip = cantilever_tip(n, 1e-5)
        assert np.linalg.norm(tip - ref) < 0.05 * L, (n, tip, ref)
