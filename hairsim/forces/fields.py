"""Position- and time-dependent force fields (Witkin, "Forces: force fields").

Every field defines a vector u(x, t) and acts on each particle in one of two modes:

* ``mode="force"``: f = u, with u in newtons per particle;
* ``mode="drag"``:  f = c (u - v), relative-velocity drag with u a flow velocity [m/s]
  and c the coupling [N s/m] (wind drag on hair and cloth).

Kinds (all kernels njit, one row of ``PARAMS_WIDTH`` floats per field):

* ``Wind``: uniform, gusty: u(t) = d (speed + gust_amplitude sin(2 pi gust_frequency t + phase)),
  d the unit direction.
* ``Vortex``: swirl about an axis through ``center``: u = strength (a x r) / (|r|^2 + core^2),
  r the offset from the axis, a the unit axis. Peaks at |r| = core, falls off like 1/|r|.
* ``Attractor``: a softened power law toward ``center`` (repeller for strength < 0):
  u = -strength (x - p) / (|x - p|^2 + eps^2)^((falloff + 1)/2); falloff 2 is softened
  inverse-square gravity. Potential (force mode)
  E = -strength/(falloff - 1) (d^2 + eps^2)^((1 - falloff)/2), or strength/2 ln(d^2 + eps^2)
  for falloff = 1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._jit import njit
from .protocol import Builtin, register

PARAMS_WIDTH = 16
WIND, VORTEX, ATTRACTOR = 0, 1, 2
MODES = {"force": 0, "drag": 1}


@njit(inline="always")
def _field_value(p, x0, x1, x2, t):
    """u(x, t) for one field row ``p`` (PARAMS_WIDTH,)."""
    kind = int(p[0])
    if kind == WIND:
        s = p[6] + p[7] * np.sin(2.0 * np.pi * p[8] * t + p[9])
        return p[3] * s, p[4] * s, p[5] * s
    if kind == VORTEX:
        r0 = x0 - p[3]
        r1 = x1 - p[4]
        r2 = x2 - p[5]
        a0, a1, a2 = p[6], p[7], p[8]
        along = r0 * a0 + r1 * a1 + r2 * a2
        r0 -= along * a0
        r1 -= along * a1
        r2 -= along * a2
        w = p[9] / (r0 * r0 + r1 * r1 + r2 * r2 + p[10] * p[10])
        return w * (a1 * r2 - a2 * r1), w * (a2 * r0 - a0 * r2), w * (a0 * r1 - a1 * r0)
    # ATTRACTOR
    d0 = x0 - p[3]
    d1 = x1 - p[4]
    d2 = x2 - p[5]
    q = d0 * d0 + d1 * d1 + d2 * d2 + p[8] * p[8]
    w = -p[6] * q ** (-0.5 * (p[7] + 1.0))
    return w * d0, w * d1, w * d2


@njit
def _field_forces(x, v, t, params, f):
    for k in range(params.shape[0]):
        p = params[k]
        drag = p[1] == 1.0
        c = p[2]
        for i in range(x.shape[0]):
            u0, u1, u2 = _field_value(p, x[i, 0], x[i, 1], x[i, 2], t)
            if drag:
                f[i, 0] += c * (u0 - v[i, 0])
                f[i, 1] += c * (u1 - v[i, 1])
                f[i, 2] += c * (u2 - v[i, 2])
            else:
                f[i, 0] += u0
                f[i, 1] += u1
                f[i, 2] += u2


@njit
def _field_energy(x, t, params):
    e = 0.0
    for k in range(params.shape[0]):
        p = params[k]
        if p[1] != 0.0:
            continue  # drag mode: dissipative
        kind = int(p[0])
        for i in range(x.shape[0]):
            if kind == WIND:
                u0, u1, u2 = _field_value(p, x[i, 0], x[i, 1], x[i, 2], t)
                e -= u0 * x[i, 0] + u1 * x[i, 1] + u2 * x[i, 2]
            elif kind == ATTRACTOR:
                d0 = x[i, 0] - p[3]
                d1 = x[i, 1] - p[4]
                d2 = x[i, 2] - p[5]
                q = d0 * d0 + d1 * d1 + d2 * d2 + p[8] * p[8]
                if p[7] == 1.0:
                    e += 0.5 * p[6] * np.log(q)
                else:
                    e -= p[6] / (p[7] - 1.0) * q ** (0.5 * (1.0 - p[7]))
    return e


class FieldPacked(NamedTuple):
    params: np.ndarray  # (1, PARAMS_WIDTH): kind, mode, coupling, then the kind's numbers


@njit(inline="always")
def _accumulate(force, x, v, m, t, f):
    _field_forces(x, v, t, force.params, f)


@njit(inline="always")
def _energy(force, x, m, t):
    return _field_energy(x, t, force.params)


register(FieldPacked, _accumulate, _energy)


def _unit(a, what):
    a = np.asarray(a, dtype=np.float64).reshape(3)
    norm = np.linalg.norm(a)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError(f"{what} must be a finite non-zero vector")
    return a / norm


@dataclass(frozen=True, kw_only=True)
class _Field(Builtin):
    """Shared plumbing: the mode ("force": magnitudes are forces; "drag": speeds, which pull
    each particle's velocity towards the field's with ``coupling`` [N s/m]), the parameter
    row and its packing. Fields have no Jacobian: the implicit integrators treat them
    explicitly."""

    mode: str = "drag"
    coupling: float = 0.01
    params: np.ndarray = field(default=None, init=False, repr=False, compare=False)  # (PARAMS_WIDTH,)

    @property
    def velocity_dependent(self) -> bool:
        return self.mode == "drag"

    @property
    def conservative(self) -> bool:
        return self.mode == "force" and self.KIND != VORTEX

    @property
    def does_work(self) -> bool:
        return not self.conservative

    def _header(self, row):
        if self.mode not in MODES:
            raise ValueError(f"field mode must be one of {sorted(MODES)}, got {self.mode!r}")
        if self.coupling < 0:
            raise ValueError("field coupling must be >= 0")
        row[0] = self.KIND
        row[1] = MODES[self.mode]
        row[2] = self.coupling

    def __post_init__(self):
        row = np.zeros(PARAMS_WIDTH)
        self._header(row)
        self._fill(row)
        object.__setattr__(self, "params", row)

    def pack(self, offsets: dict) -> FieldPacked:
        return FieldPacked(self.params.reshape(1, -1))


@dataclass(frozen=True)
class Wind(_Field):
    """Uniform wind with sinusoidal gusts. ``direction`` (3,), speeds [m/s] (drag mode) or
    force magnitudes [N] (force mode), ``gust_frequency`` [Hz], ``phase`` [rad]."""

    KIND = WIND
    direction: tuple = (1.0, 0.0, 0.0)
    speed: float = 1.0
    gust_amplitude: float = 0.0
    gust_frequency: float = 0.0
    phase: float = 0.0

    def _fill(self, row):
        row[3:6] = _unit(self.direction, "wind direction")
        row[6:10] = self.speed, self.gust_amplitude, self.gust_frequency, self.phase


@dataclass(frozen=True)
class Vortex(_Field):
    """Swirl about the axis through ``center`` (3,) [m] along ``axis`` (3,);
    ``strength`` [m^2/s] (drag) or [N m] (force); ``core`` radius [m] > 0."""

    KIND = VORTEX
    center: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)
    strength: float = 1.0
    core: float = 0.1

    def _fill(self, row):
        if not self.core > 0:
            raise ValueError("vortex core radius must be > 0")
        row[3:6] = np.asarray(self.center, dtype=np.float64).reshape(3)
        row[6:9] = _unit(self.axis, "vortex axis")
        row[9:11] = self.strength, self.core


@dataclass(frozen=True)
class Attractor(_Field):
    """Point attractor (strength > 0) or repeller (< 0) at ``center`` (3,) [m], with a
    power-law ``falloff`` exponent >= 0 and softening length ``eps`` > 0 [m]."""

    KIND = ATTRACTOR
    center: tuple = (0.0, 0.0, 0.0)
    strength: float = 1.0
    falloff: float = 2.0
    eps: float = 0.05
    mode: str = field(default="force", kw_only=True)

    def _fill(self, row):
        if not self.eps > 0 or self.falloff < 0:
            raise ValueError("attractor needs eps > 0 and falloff >= 0")
        row[3:6] = np.asarray(self.center, dtype=np.float64).reshape(3)
        row[6:9] = self.strength, self.falloff, self.eps
