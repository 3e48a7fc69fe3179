"""Materials converge: the issue-14 figures as a convergence table. Hair and cloth
cantilevers against Euler-Bernoulli and the elastica, the volume beam, drag terminal
speeds, at the resolutions the tests use (the tests assert; this prints and records).

    python bench/materials.py [--no-write]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine, markdown_table, publish  # noqa: E402
from tests.mesh import test_cloth as cloth  # noqa: E402
from tests.mesh import test_hair as hair  # noqa: E402
from tests.mesh import test_volume as volume  # noqa: E402
from tests.mesh.beams import elastica_tip, euler_bernoulli_tip  # noqa: E402


def _hair_rows():
    rows = []
    small, large = euler_bernoulli_tip(hair.RHO * hair.G, hair.L, 1e-3), elastica_tip(hair.RHO * hair.G, hair.L, 1e-5)
    for n in (10, 20, 40, 80):
        droop = -hair.cantilever_tip(n, 1e-3)[1] / small
        err = np.linalg.norm(hair.cantilever_tip(n, 1e-5) - large) / hair.L if n <= 40 else float("nan")
        rows.append(["hair", n, f"{droop:.4f}", f"{100 * err:.3f}%" if np.isfinite(err) else "-"])
    return rows


def _cloth_rows():
    rows = []
    small, large = euler_bernoulli_tip(cloth.RHO * cloth.G, cloth.L, 0.05), elastica_tip(cloth.RHO * cloth.G, cloth.L,
                                                                                         1e-4)
    for n in (16, 32, 64):
        droop = -cloth.strip_tip(n, 0.05)[1] / small
        err = np.linalg.norm(cloth.strip_tip(n, 1e-4) - large) / cloth.L if n <= 64 else float("nan")
        rows.append(["cloth", n, f"{droop:.4f}", f"{100 * err:.2f}%" if np.isfinite(err) else "-"])
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = _hair_rows() + _cloth_rows()
    ref = volume.euler_bernoulli()
    ratios = (0.25, 0.3, 0.45, 0.49)
    vol = [[f"{a}x{b}x{c}"] + [f"{volume.beam_droop((a, b, c), nu) / ref:.3f}" for nu in ratios]
           for a, b, c in ((15, 3, 3), (30, 6, 6), (40, 8, 8))]
    sag, side = cloth.hanging_sheet(False)
    sag_m, side_m = cloth.hanging_sheet(True)
    body = "\n\n".join([
        "## Materials: convergence under refinement (issue 14)",
        f"Machine: {machine()}. Command: `python bench/materials.py` ({time.perf_counter() - t0:.0f} s). Static "
        "equilibria by `hairsim.statics.settle`. Droop: the tip's droop over w L^4 / (8 EI) (hair, EI = 1e-3 N m^2) "
        "or w L^4 / (8 B) (cloth strip 0.2 x 0.05 m, B = 0.05 N m). Elastica: the tip's distance from the planar "
        "elastica over L (hair EI = 1e-5 N m^2, cloth B = 1e-4 N m).",
        markdown_table(["object", "segments / nx", "droop / EB", "elastica error"], rows),
        "Volume beam 0.2 x 0.04 x 0.04 m, E = 1 MPa, 1,000 kg/m^3 (cells along x, y, z; 6 tetrahedra each), "
        "droop over w L^4 / (8 E I) at Poisson ratios 0.25 (springs alone), 0.3 (the issue's beam) and near "
        "incompressibility, where one volume spring per tetrahedron locks as linear tetrahedra do:",
        markdown_table(["cells"] + [f"nu = {nu}" for nu in ratios], vol),
        f"Hanging 0.3 m sheet and its mirror-image mesh: sag {1e3 * sag:.3f} mm and {1e3 * sag_m:.3f} mm "
        f"(ratio {sag / sag_m:.5f}); the bottom edge's centre moves sideways {abs(side) / sag:.2e} and "
        f"{abs(side_m) / sag_m:.2e} of the sag.",
    ])
    publish("materials", body, write=not args.no_write)


if __name__ == "__main__":
    main()
