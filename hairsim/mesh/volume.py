"""Soft volumes: tetrahedra become a spring network calibrated from Young's modulus.

A network of central springs has a fully symmetric elasticity tensor (Cauchy's relations),
so the isotropic solid it can be is the one with Lame constants lambda = mu, Poisson's
ratio 1/4 (Lloyd, Szekely & Harders 2007). Each tetrahedron's six edge springs are fitted
(least squares, clamped at zero) to that tensor with mu = E / (2 (1 + nu)) from
``youngs_modulus`` E and ``poisson`` nu: a spring of length l along d with stiffness k
stores k l^2 (d.eps.d)^2 / 2, which spread over the tetrahedron's volume V is the tensor
k l^2 / V d d d d. Springs shared by tetrahedra add up. The rest of lambda,
lambda - mu = mu (4 nu - 1) / (1 - 2 nu), is a volume spring on each tetrahedron
(``hairsim.forces.volume``: energy (lambda - mu) / 2 tr(eps)^2 per unit volume), so E and
nu are both realised, for nu from 1/4 (no volume springs) to below 1/2. A network cannot
be more compressible than 1/4. Like linear tetrahedra, one volume constraint per
tetrahedron stiffens bodies near incompressibility (measured in bench/RESULTS.md).

The 7 altitude springs of each tetrahedron (Selle et al. 2008, section 3) guard against
inversion: their stiffness is ``inversion_guard`` x mu x (mean edge length), small enough
(default 1%) not to change the calibrated response much (they act at every strain: 20%
makes a beam 1.8x stiffer). Alone they do not stop a soft body from inverting on a hard
impact (a 30 cm cube at nu = 1/4 and E = 50 kPa dropped 40 cm inverts); the volume
springs of a nearly incompressible one do (the same cube at nu = 0.45 keeps every
tetrahedron above 0.53 of its rest volume at 50 kPa, 0.41 at 20 kPa).

Every spring is damped in proportion, kd = damping x ks (``damping`` [s]). Masses:
density [kg/m^3] x volume, a quarter to each vertex.

Every particle is written, the points a hexahedral mesh's conversion adds (one centre
per hexahedron, ``Topology.extra_points``) too: after the mesh's own points, in the order
of the hexahedra. Each of its 12 tetrahedra has the centre for a corner, so only with the
centres written does the output hold the volume's cells.
"""

from __future__ import annotations

import math

import numpy as np

from .body import Body
from ..errors import MeshError
from ..forces import AltitudeSprings, Springs, VolumeSprings
from ..forces.altitude import tetrahedron_terms
from .mass import lump, tetra_volumes
from .material import merge
from .roles import STRETCH, tag
from .topology import Topology

DEFAULTS = dict(youngs_modulus=2e5, poisson=0.25, damping=2e-3, inversion_guard=0.01)
EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def _multisets():
    return [(i, j, k, l) for i in range(3) for j in range(i, 3) for k in range(j, 3) for l in range(k, 3)]


def fitted_edge_stiffness(x, tets, mu):
    """Per-tetrahedron least-squares edge springs (T, 6) [N/m] for the isotropic tensor
    mu (d_ij d_kl + d_ik d_jl + d_il d_jk), clamped at zero."""
    sets = _multisets()
    delta = np.eye(3)
    target = np.array([mu * (delta[i, j] * delta[k, l] + delta[i, k] * delta[j, l] + delta[i, l] * delta[j, k])
                       for i, j, k, l in sets])
    weight = np.sqrt([24 / np.prod([math.factorial((np.array(s) == c).sum()) for c in range(3)]) for s in sets])
    vol = tetra_volumes(x, tets)
    cols = []
    for a, b in EDGES:
        e = x[tets[:, b]] - x[tets[:, a]]
        length = np.linalg.norm(e, axis=1)
        d = e / length[:, None]
        cols.append(np.stack([d[:, i] * d[:, j] * d[:, k] * d[:, l] for i, j, k, l in sets], axis=1)
                    * (length ** 2 / vol)[:, None])
    design = np.stack(cols, axis=2) * weight[None, :, None]  # (T, 15, 6)
    k = np.einsum("tij,j->ti", np.linalg.pinv(design), target * weight)
    return np.clip(k, 0.0, None)


def build_volume(top: Topology, name: str = "volume", density: float | None = 1000.0, mass: float | None = None,
                 **params) -> Body:
    """Volume body from the tetrahedra of ``top``; ``density`` [kg/m^3] or total ``mass``;
    ``params``: see DEFAULTS and the module docstring."""
    p = merge("volume", DEFAULTS, params)
    if len(top.tetra) == 0:
        raise MeshError(top.source or "<generated>", "a volume object needs tetrahedron (or hexahedron) cells")
    nu = p["poisson"]
    if not 0.25 <= nu < 0.5:
        raise ValueError(f"key 'poisson': a volume's Poisson ratio must be at least 0.25 (a spring network cannot be "
                         f"more compressible) and below 0.5, got {nu!r}")
    x = top.all_points
    tets = top.tetra
    mu = p["youngs_modulus"] / (2 * (1 + nu))
    bulk = mu * (4 * nu - 1) / (1 - 2 * nu)  # lambda - mu, what the volume springs add to the network's lambda = mu
    k_tet = fitted_edge_stiffness(x, tets, mu)
    pairs = np.sort(np.concatenate([tets[:, [a, b]] for a, b in EDGES]), axis=1)
    edges, inverse = np.unique(pairs, axis=0, return_inverse=True)
    ks = np.bincount(inverse.reshape(-1), weights=k_tet.T.reshape(-1), minlength=len(edges))
    rest = np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1)
    masses = lump(len(x), tets, tetra_volumes(x, tets), density=None if mass is not None else density, total=mass)
    unused = masses == 0
    if unused.any():
        masses[unused] = masses[~unused].mean()
    beta = p["damping"]
    springs = {"stretch": tag(Springs(edges, rest, ks, beta * ks), STRETCH)}
    altitude = None
    if p["inversion_guard"] > 0:
        idx, kind = tetrahedron_terms(tets)
        edge_len = np.mean([np.linalg.norm(x[tets[:, a]] - x[tets[:, b]], axis=1) for a, b in EDGES], axis=0)
        ka = np.repeat(p["inversion_guard"] * mu * edge_len, 7)
        altitude = AltitudeSprings.from_positions(x, idx, kind, ka, beta * ka)
    forces = [VolumeSprings.from_positions(x, tets, bulk, beta * bulk)] if bulk > 0 else []
    notes = list(top.notes) + ([f"{int(unused.sum())} points on no tetrahedron are nailed in place"] if unused.any() else [])
    return Body(name, "volume", x.copy(), masses, len(x), springs, altitude, np.flatnonzero(unused),
                {"tetra": tets.copy()}, notes=notes, forces=forces)
