"""Air drag on hair and cloth against the air's flow: linear drag on the velocity relative
to the air, per unit of the object's length or area (not per particle), so the same
material falls and flutters the same at any mesh resolution.

* Line drag (hair, particles): f_i = -c_i (v_i - u(x_i, t)), c_i = air_drag [N s/m^2]
  times the particle's share of the strand's length.
* Normal drag (cloth): f_i = -c_i ((v_i - u) . n_i) n_i, c_i = air_drag [N s/m^3] times
  the particle's share of the area, n_i its unit vertex normal (the area-weighted sum of
  its triangles' normals, from the current positions). A sheet moving edge-on feels
  nothing; falling face-down it reaches rho_A g / air_drag.

u is the sum of the scene's flow fields (``Wind`` and ``Vortex`` in drag mode:
``hairsim.forces.fields``), evaluated at the particle; still air when there are none.

Jacobian: the damping blocks C = -df/dv exactly (c_i I, or c_i n_i n_i^T as a rank-one
block); the position dependence through n_i and u(x) is treated explicitly (K = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .._jit import njit
from .fields import PARAMS_WIDTH, _field_value
from .protocol import Builtin, register


class AirPacked(NamedTuple):
    idx: np.ndarray  # (q,) particles
    c: np.ndarray  # (q,) [N s/m]
    normal: np.ndarray  # (q,) 1 for normal drag (cloth), 0 for line drag
    slot: np.ndarray  # (n,) position of particle i in idx, or -1
    tris: np.ndarray  # (t, 3) the normal-drag triangles
    flows: np.ndarray  # (k, PARAMS_WIDTH) drag-mode field rows
    normals: np.ndarray  # (q, 3) scratch
    b0: int  # first rank row in the Jacobian blocks
    p0: int  # first point row
    still_lines: bool  # line drag only, in still air (hair without winds): the short loop


@njit(inline="always")
def _flow(flows, x, i, t):
    u0 = 0.0
    u1 = 0.0
    u2 = 0.0
    for k in range(flows.shape[0]):
        a, b, c = _field_value(flows[k], x[i, 0], x[i, 1], x[i, 2], t)
        u0 += a
        u1 += b
        u2 += c
    return u0, u1, u2


@njit
def _vertex_normals(force, x):
    nrm = force.normals
    nrm[:] = 0.0
    for s in range(force.tris.shape[0]):
        a, b, c = force.tris[s, 0], force.tris[s, 1], force.tris[s, 2]
        e0, e1, e2 = x[b, 0] - x[a, 0], x[b, 1] - x[a, 1], x[b, 2] - x[a, 2]
        g0, g1, g2 = x[c, 0] - x[a, 0], x[c, 1] - x[a, 1], x[c, 2] - x[a, 2]
        n0, n1, n2 = e1 * g2 - e2 * g1, e2 * g0 - e0 * g2, e0 * g1 - e1 * g0  # 2 x area-weighted
        for p in (a, b, c):
            q = force.slot[p]
            if q >= 0:
                nrm[q, 0] += n0
                nrm[q, 1] += n1
                nrm[q, 2] += n2
    for q in range(nrm.shape[0]):
        norm = np.sqrt(nrm[q, 0] ** 2 + nrm[q, 1] ** 2 + nrm[q, 2] ** 2)
        if norm > 0.0:
            nrm[q, 0] /= norm
            nrm[q, 1] /= norm
            nrm[q, 2] /= norm


@njit
def _air_forces(force, x, v, t, f):
    if force.tris.shape[0]:
        _vertex_normals(force, x)
    for q in range(force.idx.shape[0]):
        i = force.idx[q]
        u0, u1, u2 = _flow(force.flows, x, i, t)
        r0, r1, r2 = v[i, 0] - u0, v[i, 1] - u1, v[i, 2] - u2
        c = force.c[q]
        if force.normal[q]:
            n0, n1, n2 = force.normals[q, 0], force.normals[q, 1], force.normals[q, 2]
            w = c * (r0 * n0 + r1 * n1 + r2 * n2)
            f[i, 0] -= w * n0
            f[i, 1] -= w * n1
            f[i, 2] -= w * n2
        else:
            f[i, 0] -= c * r0
            f[i, 1] -= c * r1
            f[i, 2] -= c * r2


@njit(inline="always")
def _still_line_drag(idx, c, v, f):
    """f_i -= c_i v_i (the same numbers as ``_air_forces`` with no flow and no normals)."""
    for q in range(idx.shape[0]):
        i = idx[q]
        w = c[q]
        f[i, 0] -= w * (v[i, 0] - 0.0)
        f[i, 1] -= w * (v[i, 1] - 0.0)
        f[i, 2] -= w * (v[i, 2] - 0.0)


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    if force.idx.shape[0] == 0:
        return
    if force.still_lines:
        _still_line_drag(force.idx, force.c, v, f)
        return
    _air_forces(force, x, v, t, f)


@njit
def _air_jacobian(force, x, blocks):
    """Normal-drag particles: rank-one rows c n n^T, in order; line-drag ones: c I."""
    if force.tris.shape[0]:
        _vertex_normals(force, x)
    r, p = force.b0, force.p0
    for q in range(force.idx.shape[0]):
        if force.normal[q]:
            blocks.rank_k[r] = 0.0
            blocks.rank_c[r] = force.c[q]
            for k in range(12):
                blocks.rank_g[r, k] = force.normals[q, k] if k < 3 else 0.0
            r += 1
        else:
            blocks.point_k[p] = 0.0
            blocks.point_c[p] = force.c[q]
            p += 1


@njit(inline="always")
def _jacobian(force, x, v, m, t, blocks):
    _air_jacobian(force, x, blocks)


register(AirPacked, _accumulate, jacobian=_jacobian)


@dataclass(frozen=True)
class AirDrag(Builtin):
    """Air drag on the velocity relative to the flow.

    Attributes
    ----------
    idx : ndarray (q,) int64
        The particles that feel the air.
    c : ndarray (q,) float64
        Their drag coefficients [N s/m] (air_drag times their length or area share).
    normal : ndarray (q,) bool
        Normal drag (cloth) instead of line drag.
    tris : ndarray (t, 3) int64
        The triangles whose normals the normal-drag particles use.
    flows : ndarray (k, PARAMS_WIDTH) float64
        Drag-mode field rows (``Wind.params``, ``Vortex.params``): the air's velocity.
    """

    idx: np.ndarray
    c: np.ndarray
    normal: np.ndarray
    tris: np.ndarray
    flows: np.ndarray
    conservative = False
    velocity_dependent = True

    def __post_init__(self):
        idx = np.ascontiguousarray(self.idx, dtype=np.int64).reshape(-1)
        c = np.ascontiguousarray(np.broadcast_to(np.asarray(self.c, dtype=np.float64), idx.shape)).copy()
        if not np.all(np.isfinite(c)) or np.any(c < 0):
            raise ValueError("air drag coefficients must be finite and >= 0")
        object.__setattr__(self, "idx", idx)
        object.__setattr__(self, "c", c)
        object.__setattr__(self, "normal", np.ascontiguousarray(np.broadcast_to(self.normal, idx.shape), np.int64))
        object.__setattr__(self, "tris", np.ascontiguousarray(self.tris, dtype=np.int64).reshape(-1, 3))
        object.__setattr__(self, "flows", np.ascontiguousarray(self.flows, dtype=np.float64).reshape(-1, PARAMS_WIDTH))

    @property
    def active(self) -> bool:
        return self.idx.shape[0] > 0

    @property
    def does_work(self) -> bool:
        return self.flows.shape[0] > 0  # moving air; still air only dissipates

    def blocks(self, n: int) -> dict:
        on = self.normal.astype(bool)
        return {"point": self.idx[~on], "rank": np.repeat(self.idx[on, None], 4, axis=1)}

    def pack(self, offsets: dict) -> AirPacked:
        n = int(max(self.idx.max(initial=-1), self.tris.max(initial=-1))) + 1
        slot = np.full(n, -1, np.int64)
        slot[self.idx] = np.arange(self.idx.shape[0])
        still_lines = self.flows.shape[0] == 0 and not np.any(self.normal)
        return AirPacked(self.idx, self.c, self.normal, slot, self.tris, self.flows, np.zeros((self.idx.shape[0], 3)),
                         int(offsets.get("rank", 0)), int(offsets.get("point", 0)), still_lines)
