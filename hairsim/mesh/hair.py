"""Hair: segments become strands of springs calibrated from the rod's moduli.

A strand is a Kirchhoff rod with stretching stiffness EA [N], bending stiffness EI
[N m^2] and twisting stiffness GJ [N m^2] (``hairsim.mesh.material.rod_moduli``). It is
built from Witkin's damped springs and Selle, Lentine & Fedkiw's (2008) altitude springs,
with every constant derived from the moduli and the local segment lengths, so that a
refined strand converges to the rod (a cantilever's droop to Euler-Bernoulli's w L^4 /
(8 EI) at second order, its large deflection to the elastica: tests/mesh/test_hair.py).

Each segment j (p_j, p_j+1), length D_j, gets one virtual particle

    q_j = p_j + D_j / 2 e_j,

with e_j a unit normal that is parallel-transported along the strand and turned 90
degrees about it from one segment to the next, so the triangles (p_j, p_j+1, q_j) are
material frames that alternate between two perpendicular planes. Springs:

* stretch (p_j, p_j+1): ks = EA / D_j;
* frame (q_j, p_j) and (q_j, p_j+1): ks = 64 (EI + GJ) / D_j^3 and 80 (EI + GJ) / D_j^3,
  which hold each frame triangle's shape without limiting the step more than bending;
* at every joint i (between segments i-1 and i, Voronoi length l_i), three altitude
  springs: bending point-face (p_i+1; p_i-1, p_i, q_i-1) with ks = EI / (l_i D_i^2) and
  (p_i-1; p_i, p_i+1, q_i) with ks = EI / (l_i D_i-1^2), one per bending plane, and a
  twisting edge-edge term (q_i-1, q_i; p_i-1, p_i) with
  ks = 128 GJ (EI + GJ) / (D^3 (4 EI + 3 GJ)), D^3 = D_i-1 D_i l_i.

Every spring is damped in proportion, kd = damping x ks (Rayleigh, ``damping`` [s]).
Masses: a quarter of each segment's mass to its virtual particle (simulated, never
written out) and to its first end, half to its second end, which keeps the segment's
centre of mass at its midpoint.

Clamped roots (``clamp_root``, the default): a nailed ghost segment continues the strand
one segment behind the root, with its own nailed virtual particle, and the root joint is
a joint like any other with half a Voronoi length (the trapezoid rule that makes the
clamp second order). Unclamped roots are hinges (the root alone is nailed).
"""

from __future__ import annotations

import numpy as np

from .body import Body
from ..errors import MeshError
from ..forces import AltitudeSprings, Springs
from ..forces.altitude import EDGE_EDGE, POINT_FACE
from .material import PRESETS, merge, rod_moduli
from .roles import FRAME, tag
from .topology import Topology

ROOTS = ("lowest", "highest", "top", "bottom")
_HAIR = PRESETS["human_hair"]
_AREA = np.pi * _HAIR["radius"] ** 2
DEFAULT_LINEAR_DENSITY = _HAIR["density"] * _AREA  # kg/m, the human_hair preset
# The human_hair preset's rod moduli, and damping, air drag (see docs/scenes.md)
ROD_DEFAULTS = dict(stretch_stiffness=_HAIR["youngs_modulus"] * _AREA,
                    bending_stiffness=_HAIR["youngs_modulus"] * np.pi * _HAIR["radius"] ** 4 / 4,
                    twist_stiffness=_HAIR["shear_modulus"] * np.pi * _HAIR["radius"] ** 4 / 2)
DEFAULTS = dict(stretch_stiffness=None, bending_stiffness=None, twist_stiffness=None, youngs_modulus=None,
                shear_modulus=None, radius=None, damping=1e-4, air_drag=2e-4)


def order_strands(lines: np.ndarray, x: np.ndarray, root: str = "lowest", source: str = "") -> list:
    """Split segments into strands, each an index array from root to tip.

    ``root`` chooses which end of each strand is the root: the lowest or highest point
    index, or the top (largest z) or bottom (smallest z) end.
    """
    if root not in ROOTS:
        raise ValueError(f"root must be one of {', '.join(ROOTS)}, got {root!r}")
    n = x.shape[0]
    nbrs = [[] for _ in range(n)]
    for a, b in lines:
        nbrs[a].append(int(b))
        nbrs[b].append(int(a))
    seen = np.zeros(n, bool)
    strands = []
    for start in range(n):
        if seen[start] or len(nbrs[start]) != 1:
            continue
        path = [start]
        seen[start] = True
        prev, cur = -1, start
        while True:
            nxt = [p for p in nbrs[cur] if p != prev]
            if not nxt:
                break
            prev, cur = cur, nxt[0]
            seen[cur] = True
            path.append(cur)
        ends = (path[0], path[-1])
        flip = {"lowest": ends[1] < ends[0], "highest": ends[1] > ends[0],
                "top": x[ends[1], 2] > x[ends[0], 2], "bottom": x[ends[1], 2] < x[ends[0], 2]}[root]
        strands.append(np.asarray(path[::-1] if flip else path, dtype=np.int64))
    loop = [i for i in range(n) if nbrs[i] and not seen[i]]
    if loop:
        raise MeshError(source or "<generated>", f"a strand through point {loop[0]} is a closed loop; "
                                                 "hair strands need a root and a tip")
    strands.sort(key=lambda s: int(min(s[0], s[-1])))
    return strands


def _perpendicular(t):
    axis = np.eye(3)[np.argmin(np.abs(t))]
    p = np.cross(t, axis)
    return p / np.linalg.norm(p)


def _rotate(v, axis, angle):
    """Rodrigues' rotation of v about the unit axis."""
    return v * np.cos(angle) + np.cross(axis, v) * np.sin(angle) + axis * np.dot(axis, v) * (1 - np.cos(angle))


def frames(p):
    """Unit normals e_j (s, 3) of one strand's segments: parallel-transported from a
    perpendicular of the first tangent, turned a further 90 degrees per segment."""
    seg = np.diff(p, axis=0)
    t = seg / np.linalg.norm(seg, axis=1)[:, None]
    ref = _perpendicular(t[0])
    out = np.empty_like(t)
    for k in range(len(t)):
        if k:  # parallel transport of the reference from t[k-1] to t[k]
            axis = np.cross(t[k - 1], t[k])
            s = np.linalg.norm(axis)
            if s > 1e-12:
                ref = _rotate(ref, axis / s, np.arctan2(s, np.dot(t[k - 1], t[k])))
            ref -= np.dot(ref, t[k]) * t[k]
            ref /= np.linalg.norm(ref)
        out[k] = _rotate(ref, t[k], (k % 4) * np.pi / 2)
    return out


class _Strands:
    """Accumulates the particles and spring terms of all strands (global indices)."""

    def __init__(self, x_real):
        self.x = [np.asarray(x_real, dtype=np.float64)]
        self.n = len(x_real)
        self.mass = np.zeros(self.n)
        self.extra_mass = []
        self.stretch, self.frame, self.alt, self.nailed = [], [], [], []

    def add(self, position, mass) -> int:
        self.x.append(np.asarray(position, dtype=np.float64).reshape(1, 3))
        self.extra_mass.append(mass)
        self.n += 1
        return self.n - 1

    def strand(self, s, pts, rho, ea, ei, gj, clamp):
        seg = np.diff(pts, axis=0)
        d = np.linalg.norm(seg, axis=1)
        e = frames(pts)
        rigid = ei + gj > 0
        q = [self.add(pts[j] + 0.5 * d[j] * e[j], 0.25 * rho * d[j]) for j in range(len(d))] if rigid else []
        for j, dj in enumerate(d):  # each segment's centre of mass stays at its midpoint
            self.mass[s[j]] += (0.25 if rigid else 0.5) * rho * dj
            self.mass[s[j + 1]] += 0.5 * rho * dj
            self.stretch.append((s[j], s[j + 1], ea / dj))
            if rigid:
                c = (ei + gj) / dj ** 3
                self.frame += [(q[j], s[j], 64 * c), (q[j], s[j + 1], 80 * c)]
        if not rigid:
            return
        idx, lengths = [int(i) for i in s], list(d)
        if clamp:  # the nailed ghost segment behind the root, with its frame
            ghost = self.add(pts[0] - seg[0], rho * d[0])
            e_ghost = _rotate(e[0], seg[0] / d[0], -np.pi / 2)
            q_ghost = self.add(pts[0] - seg[0] + 0.5 * d[0] * e_ghost, rho * d[0])
            self.nailed += [ghost, q_ghost]
            idx, lengths, q = [ghost] + idx, [d[0]] + lengths, [q_ghost] + q
        self._joints(idx, lengths, q, ei, gj, clamp)

    def _joints(self, idx, d, q, ei, gj, clamp):
        """Altitude terms at the joints between consecutive segments of ``idx``."""
        twist = 128 * gj * (ei + gj) / (4 * ei + 3 * gj)
        for i in range(1, len(idx) - 1):
            voronoi = 0.5 * d[i] if (clamp and i == 1) else 0.5 * (d[i - 1] + d[i])
            a, b, c = idx[i - 1], idx[i], idx[i + 1]
            self.alt.append(((c, a, b, q[i - 1]), POINT_FACE, ei / (voronoi * d[i] ** 2)))
            self.alt.append(((a, b, c, q[i]), POINT_FACE, ei / (voronoi * d[i - 1] ** 2)))
            self.alt.append(((q[i - 1], q[i], a, b), EDGE_EDGE, twist / (d[i - 1] * d[i] * 0.5 * (d[i - 1] + d[i]))))


def _springs(x, terms, beta):
    pairs = np.asarray([t[:2] for t in terms], dtype=np.int64).reshape(-1, 2)
    ks = np.asarray([t[2] for t in terms], dtype=np.float64)
    return Springs.from_positions(x, pairs, ks, beta * ks)


def _material(params, density):
    p = merge("hair", DEFAULTS, params)
    if p["youngs_modulus"] is None and p["radius"] is None:
        p.update({k: v for k, v in ROD_DEFAULTS.items() if p[k] is None})
    ea, ei, gj, rho = rod_moduli({**p, "density": density})
    return p, ea, ei, gj, rho


def build_hair(top: Topology, name: str = "hair", density: float | None = None, mass: float | None = None,
               root: str = "lowest", nail_roots: bool = True, clamp_root: bool = True, **params) -> Body:
    """Hair body from the segments of ``top`` (points not on any segment are nailed).

    Roots are nailed by default; with ``clamp_root`` they are clamped (see the module
    docstring). ``density`` is linear [kg/m] with stretch/bending/twist_stiffness, or
    volumetric [kg/m^3] with youngs_modulus and radius (default: the linear density of
    the human_hair preset); or give the total ``mass`` [kg]. ``params``: see DEFAULTS.
    """
    if len(top.lines) == 0:
        raise MeshError(top.source or "<generated>", "a hair object needs line (segment) cells")
    p, ea, ei, gj, rho = _material(params, density)
    rho = DEFAULT_LINEAR_DENSITY if rho is None else rho
    x_real = top.points
    n = len(x_real)
    net = _Strands(x_real)
    strands = order_strands(top.lines, x_real, root, top.source)
    for s in strands:
        net.strand(s, x_real[s], rho, ea, ei, gj, clamp_root and nail_roots)
    x = np.concatenate(net.x)
    masses = np.concatenate([net.mass, np.asarray(net.extra_mass, dtype=np.float64)])
    unused = np.setdiff1d(np.arange(n), top.lines.ravel())
    if len(unused):
        masses[unused] = masses[:n][masses[:n] > 0].mean()
    material = np.ones(len(masses), bool)
    material[net.nailed] = False  # the clamps' ghost particles carry no part of the strand
    material[unused] = False
    length_share = np.where(material, masses / rho, 0.0)  # [m] of strand each particle stands for
    if mass is not None:
        masses[material] *= float(mass) / masses[material].sum()
    beta = p["damping"]
    springs = {"stretch": _springs(x, net.stretch, beta), "frame": tag(_springs(x, net.frame, beta), FRAME)}
    altitude = None
    if net.alt:
        idx = np.asarray([a[0] for a in net.alt], dtype=np.int64)
        kind = np.asarray([a[1] for a in net.alt], dtype=np.int64)
        ks = np.asarray([a[2] for a in net.alt])
        altitude = AltitudeSprings.from_positions(x, idx, kind, ks, beta * ks)
    roots = np.array([s[0] for s in strands] if nail_roots else [], dtype=np.int64)
    nailed = np.unique(np.concatenate([roots, np.asarray(net.nailed, dtype=np.int64), unused])).astype(np.int64)
    notes = list(top.notes)
    if len(unused):
        notes.append(f"{len(unused)} points on no segment are nailed in place")
    body = Body(name, "hair", x, masses, n, springs, altitude, nailed, {"line": top.lines.copy()}, strands, notes)
    if p["air_drag"] > 0:  # per unit length [N s/m^2] times each particle's length share
        body.air_drag = p["air_drag"] * length_share
    return body
