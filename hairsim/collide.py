"""Colliders and contact (Witkin, "Bouncing off the Walls"), in njit over all particles.

Detection. A particle collides when it is within ``eps`` of the collider and heading in:
(x - P) . N < eps and N . v < 0 (velocities relative to a moving collider). Each substep
is tested as the segment the particle travelled, not only its end point, so a fast
particle cannot tunnel through a plane or a thin sphere shell.

Response (after each substep). At the time of impact the velocity becomes
v' = v_T - k_r v_N (restitution k_r), with Coulomb friction taking up to
mu (1 + k_r) |v_N| off v_T; the particle continues with v' for the rest of the substep
and is finally projected out of the collider.

Contact force (during force evaluation). For a particle in contact (within eps, not
separating), the inward normal part of the force is cancelled, F' = F_T, so resting
particles neither sink nor jitter; R = -F.N is the normal reaction. Friction at the
force level: the tangential force that would stop the particle within this substep,
clamped to the Coulomb cone mu R. A static particle keeps exactly zero velocity; a
sliding one decelerates by mu R / m (on a slope: a = g (sin t - mu cos t)).

Kinds: an infinite ``Plane`` (point, normal), a ``Sphere`` (centre, radius; the centre may
follow linear keyframes) and a static ``Capsule`` (segment a-b, radius; detection at the
end point only).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._jit import njit, pnjit, prange
from .keyframes import interval

#: Per-particle collision loops go parallel from this many particles (by size only, so
#: results never depend on the thread count; each particle writes only itself).
PARALLEL_MIN_PARTICLES = 512

PLANE, SPHERE, CAPSULE = 0, 1, 2

#: m/s: impacts slower than this are inelastic (PhysX's default bounce threshold), so a
#: bouncing particle comes to rest: it must exceed the k_r g h / (1 + k_r) a resting
#: particle would keep bouncing at (0.08 m/s at h = 1/60).
BOUNCE_THRESHOLD = 0.2


@dataclass(frozen=True, kw_only=True)
class _Surface:
    """What every collider's surface has: restitution k_r, Coulomb friction mu, the contact
    distance eps [m] and the speed [m/s] below which an impact is inelastic."""

    restitution: float = 0.0
    friction: float = 0.0
    eps: float = 1e-4
    bounce_threshold: float = BOUNCE_THRESHOLD


@dataclass(frozen=True)
class Plane(_Surface):
    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Sphere(_Surface):
    center: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.1
    times: tuple = ()  # keyframed centre: times (k,) [s] and centers (k, 3) [m]
    centers: tuple = ()

    def center_at(self, t: float) -> np.ndarray:
        """The centre (3,) [m] at time t (it follows ``centers`` at ``times``, if given)."""
        if not len(self.times):
            return np.asarray(self.center, dtype=np.float64)
        col = pack([self])
        return np.array(_center(col.col_geom, col.col_key_ptr, col.col_key_t, col.col_key_x, 0, float(t))[:3])


@dataclass(frozen=True)
class Capsule(_Surface):
    a: tuple = (0.0, 0.0, 0.0)
    b: tuple = (0.0, 0.0, 1.0)
    radius: float = 0.05


class ColliderModel(NamedTuple):
    """All colliders, packed: one row of parameters each plus keyframes (CSR). The
    kernels take any tuple with these ``col_`` fields (this one, or the flat ForceModel)."""

    col_kind: np.ndarray  # (c,) int64
    col_geom: np.ndarray  # (c, 8): plane point, normal | sphere centre, radius | capsule a
    col_geom2: np.ndarray  # (c, 4): capsule b, radius
    col_kr: np.ndarray  # (c,) restitution
    col_mu: np.ndarray  # (c,) friction
    col_eps: np.ndarray  # (c,) contact thickness [m]
    col_bounce: np.ndarray  # (c,) bounce threshold [m/s]
    col_key_ptr: np.ndarray  # (c+1,) keyframes of moving centres
    col_key_t: np.ndarray
    col_key_x: np.ndarray
    col_h: np.ndarray  # (1,) the current substep [s], written by the frame loops
    col_skip: np.ndarray  # (2,) int64: particles lo <= i < hi (virtual ones) do not collide


def _check(c):
    if not (0.0 <= c.restitution <= 1.0):
        raise ValueError(f"collider restitution must be in [0, 1], got {c.restitution}")
    if not (c.friction >= 0):
        raise ValueError(f"collider friction must be >= 0, got {c.friction}")
    if not (c.eps > 0):
        raise ValueError("collider eps must be > 0")
    if not (c.bounce_threshold >= 0):
        raise ValueError(f"collider bounce_threshold must be >= 0, got {c.bounce_threshold}")


def pack(colliders, skip=(0, 0)) -> ColliderModel:
    """The colliders as arrays; particles skip[0] <= i < skip[1] pass through them (hair's
    virtual frame particles: the visible strand rests on what it touches)."""
    colliders = list(colliders)
    n = len(colliders)
    kind = np.zeros(n, np.int64)
    geom, geom2 = np.zeros((n, 8)), np.zeros((n, 4))
    kr, mu, eps, bounce = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    ptr, key_t, key_x = [0], [], []
    for k, c in enumerate(colliders):
        _check(c)
        kr[k], mu[k], eps[k], bounce[k] = c.restitution, c.friction, c.eps, c.bounce_threshold
        if isinstance(c, Plane):
            nrm = np.asarray(c.normal, dtype=np.float64)
            if not np.linalg.norm(nrm) > 0:
                raise ValueError("plane normal must be non-zero")
            kind[k] = PLANE
            geom[k, :3], geom[k, 3:6] = c.point, nrm / np.linalg.norm(nrm)
        elif isinstance(c, Sphere):
            if not c.radius > 0:
                raise ValueError("sphere radius must be > 0")
            kind[k] = SPHERE
            geom[k, :3], geom[k, 3] = c.center, c.radius
            if len(c.times):
                t = np.asarray(c.times, dtype=np.float64)
                if np.any(np.diff(t) <= 0):
                    raise ValueError("sphere path times must be strictly increasing")
                key_t.append(t)
                key_x.append(np.asarray(c.centers, dtype=np.float64).reshape(len(t), 3))
        elif isinstance(c, Capsule):
            if not c.radius > 0:
                raise ValueError("capsule radius must be > 0")
            kind[k] = CAPSULE
            geom[k, :3], geom2[k, :3], geom2[k, 3] = c.a, c.b, c.radius
        else:
            raise TypeError(f"unknown collider {c!r}")
        ptr.append(ptr[-1] + (len(key_t[-1]) if isinstance(c, Sphere) and len(c.times) else 0))
    return ColliderModel(kind, geom, geom2, kr, mu, eps, bounce, np.asarray(ptr, np.int64),
                         np.concatenate(key_t) if key_t else np.zeros(0),
                         np.concatenate(key_x).reshape(-1, 3) if key_x else np.zeros((0, 3)), np.zeros(1),
                         np.asarray(skip, np.int64).reshape(2))


# The kernels below use scalar arithmetic only: a small numpy temporary inside these
# per-particle loops is a heap allocation, and they made a 1,600-particle cloth on two
# colliders 30x slower (10 ms per substep).
@njit(inline="always")
def _center(g, kp, kt, kx, k, t):
    """Centre (cx, cy, cz) and velocity (vx, vy, vz) of collider k at time t."""
    lo, hi = kp[k], kp[k + 1]
    if hi == lo:
        return g[k, 0], g[k, 1], g[k, 2], 0.0, 0.0, 0.0
    j, w, rate = interval(kt, lo, hi, t)
    if rate == 0.0:
        return kx[j, 0], kx[j, 1], kx[j, 2], 0.0, 0.0, 0.0
    span = kt[j + 1] - kt[j]
    d0, d1, d2 = kx[j + 1, 0] - kx[j, 0], kx[j + 1, 1] - kx[j, 1], kx[j + 1, 2] - kx[j, 2]
    return kx[j, 0] + w * d0, kx[j, 1] + w * d1, kx[j, 2] + w * d2, d0 / span, d1 / span, d2 / span


@njit(inline="always")
def _radial(r0, r1, r2, radius):
    rl = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if rl > 0.0:
        return rl - radius, r0 / rl, r1 / rl, r2 / rl
    return -radius, 0.0, 0.0, 1.0


@njit(inline="always")
def point_distance(kinds, g, g2, kp, kt, kx, k, p0, p1, p2, t):
    """Signed distance d, outward normal (n0, n1, n2) and collider velocity (w0, w1, w2)
    at point p, time t."""
    kind = kinds[k]
    if kind == PLANE:
        n0, n1, n2 = g[k, 3], g[k, 4], g[k, 5]
        return (p0 - g[k, 0]) * n0 + (p1 - g[k, 1]) * n1 + (p2 - g[k, 2]) * n2, n0, n1, n2, 0.0, 0.0, 0.0
    if kind == SPHERE:
        c0, c1, c2, w0, w1, w2 = _center(g, kp, kt, kx, k, t)
        d, n0, n1, n2 = _radial(p0 - c0, p1 - c1, p2 - c2, g[k, 3])
        return d, n0, n1, n2, w0, w1, w2
    a0, a1, a2 = g[k, 0], g[k, 1], g[k, 2]
    b0, b1, b2 = g2[k, 0] - a0, g2[k, 1] - a1, g2[k, 2] - a2
    s = ((p0 - a0) * b0 + (p1 - a1) * b1 + (p2 - a2) * b2) / (b0 * b0 + b1 * b1 + b2 * b2)
    s = min(1.0, max(0.0, s))
    d, n0, n1, n2 = _radial(p0 - a0 - s * b0, p1 - a1 - s * b1, p2 - a2 - s * b2, g2[k, 3])
    return d, n0, n1, n2, 0.0, 0.0, 0.0


@njit(inline="always")
def _impact_fraction(kinds, g, g2, kp, kt, kx, k, x0, y0, z0, x1, y1, z1, t0, t1):
    """Fraction s in [0, 1] of the substep at which the segment p0 -> p1 first enters
    collider k (relative motion for a moving sphere); -1 if it does not."""
    kind = kinds[k]
    if kind == PLANE:
        n0, n1, n2 = g[k, 3], g[k, 4], g[k, 5]
        d0 = (x0 - g[k, 0]) * n0 + (y0 - g[k, 1]) * n1 + (z0 - g[k, 2]) * n2
        d1 = (x1 - g[k, 0]) * n0 + (y1 - g[k, 1]) * n1 + (z1 - g[k, 2]) * n2
        if d1 >= 0.0:
            return -1.0
        return d0 / (d0 - d1) if d0 > 0.0 else 0.0
    if kind == SPHERE:
        c0, c1, c2, _, _, _ = _center(g, kp, kt, kx, k, t0)
        e0, e1, e2, _, _, _ = _center(g, kp, kt, kx, k, t1)
        r0, r1, r2 = x0 - c0, y0 - c1, z0 - c2
        q0, q1, q2 = (x1 - e0) - r0, (y1 - e1) - r1, (z1 - e2) - r2
        R = g[k, 3]
        a = q0 * q0 + q1 * q1 + q2 * q2
        b = 2.0 * (r0 * q0 + r1 * q1 + r2 * q2)
        c = r0 * r0 + r1 * r1 + r2 * r2 - R * R
        if c <= 0.0:
            return 0.0  # started inside
        disc = b * b - 4.0 * a * c
        if a == 0.0 or disc < 0.0:
            return -1.0
        s = (-b - np.sqrt(disc)) / (2.0 * a)
        return s if 0.0 <= s <= 1.0 else -1.0
    d, _, _, _, _, _, _ = point_distance(kinds, g, g2, kp, kt, kx, k, x1, y1, z1, t1)
    return 1.0 if d < 0.0 else -1.0


@njit
def collide(col, x_prev, x, v, inv_mass, t0, t1):
    """Collision response after a substep from t0 to t1 (x_prev: positions at t0)."""
    _collide(col.col_kind, col.col_geom, col.col_geom2, col.col_key_ptr, col.col_key_t, col.col_key_x,
             col.col_kr, col.col_mu, col.col_bounce, col.col_skip, x_prev, x, v, inv_mass, t0, t1)


@njit
def _collide(kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1):
    if x.shape[0] >= PARALLEL_MIN_PARTICLES:
        _collide_parallel(kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1)
    else:
        for i in range(x.shape[0]):
            _collide_one(i, kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1)


@pnjit
def _collide_parallel(kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1):
    for i in prange(x.shape[0]):
        _collide_one(i, kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1)


@njit(inline="always")
def _collide_one(i, kinds, g, g2, kp, kt, kx, kr_all, mu_all, bounce, skip, x_prev, x, v, inv_mass, t0, t1):
    h = t1 - t0
    if inv_mass[i] != 0.0 and not skip[0] <= i < skip[1]:
        for k in range(kinds.shape[0]):
            s = _impact_fraction(kinds, g, g2, kp, kt, kx, k, x_prev[i, 0], x_prev[i, 1], x_prev[i, 2], x[i, 0], x[i, 1], x[i, 2], t0, t1)
            if s < 0.0:
                continue
            h0 = x_prev[i, 0] + s * (x[i, 0] - x_prev[i, 0])
            h1 = x_prev[i, 1] + s * (x[i, 1] - x_prev[i, 1])
            h2 = x_prev[i, 2] + s * (x[i, 2] - x_prev[i, 2])
            d, n0, n1, n2, w0, w1, w2 = point_distance(kinds, g, g2, kp, kt, kx, k, h0, h1, h2, t0 + s * h)
            r0, r1, r2 = v[i, 0] - w0, v[i, 1] - w1, v[i, 2] - w2
            vn = r0 * n0 + r1 * n1 + r2 * n2
            if vn < 0.0:
                t_0, t_1, t_2 = r0 - vn * n0, r1 - vn * n1, r2 - vn * n2
                vtl = np.sqrt(t_0 * t_0 + t_1 * t_1 + t_2 * t_2)
                scale = 1.0
                kr = kr_all[k] if -vn > bounce[k] else 0.0
                if vtl > 0.0:
                    scale = max(0.0, 1.0 - mu_all[k] * (1.0 + kr) * (-vn) / vtl)
                v[i, 0] = scale * t_0 - kr * vn * n0 + w0
                v[i, 1] = scale * t_1 - kr * vn * n1 + w1
                v[i, 2] = scale * t_2 - kr * vn * n2 + w2
            rest = (1.0 - s) * h
            x[i, 0] = h0 + rest * v[i, 0]
            x[i, 1] = h1 + rest * v[i, 1]
            x[i, 2] = h2 + rest * v[i, 2]
            d1, m0, m1, m2, u0, u1, u2 = point_distance(kinds, g, g2, kp, kt, kx, k, x[i, 0], x[i, 1], x[i, 2], t1)
            if d1 < 0.0:  # still inside (started inside, or pushed by a moving collider)
                x[i, 0] -= d1 * m0
                x[i, 1] -= d1 * m1
                x[i, 2] -= d1 * m2
                vn1 = (v[i, 0] - u0) * m0 + (v[i, 1] - u1) * m1 + (v[i, 2] - u2) * m2
                if vn1 < 0.0:
                    v[i, 0] -= vn1 * m0
                    v[i, 1] -= vn1 * m1
                    v[i, 2] -= vn1 * m2


@njit
def contact_forces(col, x, v, inv_mass, t, f):
    """Cancel the inward normal force of particles in contact (F' = F_T) and apply
    Coulomb friction at the force level (see the module docstring)."""
    _contact(col.col_kind, col.col_geom, col.col_geom2, col.col_key_ptr, col.col_key_t, col.col_key_x,
             col.col_mu, col.col_eps, col.col_h[0], col.col_skip, x, v, inv_mass, t, f)


@njit
def _contact(kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f):
    if x.shape[0] >= PARALLEL_MIN_PARTICLES:
        _contact_parallel(kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f)
    else:
        for i in range(x.shape[0]):
            _contact_one(i, kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f)


@pnjit
def _contact_parallel(kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f):
    for i in prange(x.shape[0]):
        _contact_one(i, kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f)


@njit(inline="always")
def _contact_one(i, kinds, g, g2, kp, kt, kx, mu_all, eps, h, skip, x, v, inv_mass, t, f):
    if inv_mass[i] != 0.0 and not skip[0] <= i < skip[1]:
        for k in range(kinds.shape[0]):
            d, n0, n1, n2, w0, w1, w2 = point_distance(kinds, g, g2, kp, kt, kx, k, x[i, 0], x[i, 1], x[i, 2], t)
            if d >= eps[k]:
                continue
            r0, r1, r2 = v[i, 0] - w0, v[i, 1] - w1, v[i, 2] - w2
            vn = r0 * n0 + r1 * n1 + r2 * n2
            if vn > 1e-9:
                continue  # separating
            fn = f[i, 0] * n0 + f[i, 1] * n1 + f[i, 2] * n2
            if fn >= 0.0:
                continue
            f[i, 0] -= fn * n0
            f[i, 1] -= fn * n1
            f[i, 2] -= fn * n2
            mu = mu_all[k]
            if mu > 0.0 and h > 0.0:
                m_over_h = 1.0 / (inv_mass[i] * h)
                ft_n = f[i, 0] * n0 + f[i, 1] * n1 + f[i, 2] * n2
                s0 = -(f[i, 0] - ft_n * n0) - (r0 - vn * n0) * m_over_h
                s1 = -(f[i, 1] - ft_n * n1) - (r1 - vn * n1) * m_over_h
                s2 = -(f[i, 2] - ft_n * n2) - (r2 - vn * n2) * m_over_h
                sl = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
                limit = mu * (-fn)
                w = 1.0 if sl <= limit else limit / sl
                f[i, 0] += w * s0
                f[i, 1] += w * s1
                f[i, 2] += w * s2


def distances(colliders_model, x, t=0.0):
    """Signed distance (n, c) of every point to every collider (for invariant checks)."""
    out = np.empty((x.shape[0], colliders_model.col_kind.shape[0]))
    _distances(colliders_model, x, t, out)
    return out


@njit
def _distances(col, x, t, out):
    for i in range(x.shape[0]):
        for k in range(col.col_kind.shape[0]):
            out[i, k] = point_distance(col.col_kind, col.col_geom, col.col_geom2, col.col_key_ptr, col.col_key_t,
                                  col.col_key_x, k, x[i, 0], x[i, 1], x[i, 2], t)[0]
