"""Contact inside the implicit solves: colliders as velocity constraints of the linear
systems (Baraff & Witkin 1998, "Large Steps in Cloth Simulation", section 5), not as a
force filter and a position fix-up around them.

At the start of each solve, ``begin`` first lets the particles within a collider's
``eps`` that approach it faster than its bounce threshold bounce (v_N -> -k_r v_N, with
Coulomb friction taking up to mu (1 + k_r) |v_N| off v_T, as ``collide`` does), then
finds the particles resting on it: within ``eps``, approaching (slower than the threshold,
or any speed without restitution) or pushed into it. Such a particle's velocity after the
step has no normal component relative to the collider: the normal becomes a constrained
direction of the CG filter (``linalg.pcg``), with the velocity change ``target`` it
prescribes. After a solve, ``add_impacts`` constrains the particles whose new position
would be inside a collider to arrive on its surface at the step's end, and the solve is
repeated: no position is ever fixed up after the solve, which fed the elastic energy of
the displacement back into stiff strands. Coulomb friction uses the normal force
R = -f.n of the forces at the start of the solve (lagged, so the solve stays linear and
smooth):

* static: if the tangential force that would stop the particle relative to the collider
  within the step, s = -(f_T + m v_T / h), is within mu R, the particle sticks: all three
  directions are constrained to the collider's velocity;
* sliding: otherwise the constant force mu R s / |s| acts through the step.

The collision response after the substep (``collide.collide``) still runs for every
particle and keeps the no-tunnelling guarantee; after these solves it has nothing left
to do but rounding.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit
from .collide import point_distance


@njit
def begin(col, x, v, f, inv_mass, t, h, count, normal, target, fric):
    """Bounce the fast impacts (v changes), then fill count (n,), normal (n, 3, 3)
    orthonormal constrained directions, target (n, 3) the velocity change along them, and
    fric (n, 3) the sliding friction force, from the state (x, v) at time t and the total
    force f without contact."""
    kinds = col.col_kind
    for i in range(x.shape[0]):
        count[i] = 0
        for c in range(3):
            target[i, c] = 0.0
            fric[i, c] = 0.0
        if inv_mass[i] == 0.0 or col.col_skip[0] <= i < col.col_skip[1]:
            continue
        for k in range(kinds.shape[0]):
            if count[i] >= 3:
                break
            d, n0, n1, n2, w0, w1, w2 = point_distance(kinds, col.col_geom, col.col_geom2, col.col_key_ptr,
                                                       col.col_key_t, col.col_key_x, k, x[i, 0], x[i, 1], x[i, 2], t)
            if d >= col.col_eps[k]:
                continue
            r0, r1, r2 = v[i, 0] - w0, v[i, 1] - w1, v[i, 2] - w2
            vn = r0 * n0 + r1 * n1 + r2 * n2
            fn = f[i, 0] * n0 + f[i, 1] * n1 + f[i, 2] * n2
            bounce = col.col_bounce[k]
            if vn > bounce or (vn >= 0.0 and fn >= 0.0):
                continue  # separating
            if vn < -bounce and col.col_kr[k] > 0.0:
                _bounce(i, v, col.col_kr[k], col.col_mu[k], r0, r1, r2, vn, n0, n1, n2)
                continue
            _add_direction(i, count, normal, target, n0, n1, n2, -vn)
            mu = col.col_mu[k]
            if mu > 0.0 and fn < 0.0:
                _friction(i, count, target, fric, mu * (-fn), f, r0, r1, r2, vn, fn, n0, n1, n2, 1.0 / inv_mass[i],
                          h)


@njit(inline="always")
def _add_direction(i, count, normal, target, n0, n1, n2, dvn):
    """Constrain the direction n (orthogonalised against the earlier ones) to the velocity
    change dvn along it."""
    for q in range(count[i]):
        a = n0 * normal[i, q, 0] + n1 * normal[i, q, 1] + n2 * normal[i, q, 2]
        n0, n1, n2 = n0 - a * normal[i, q, 0], n1 - a * normal[i, q, 1], n2 - a * normal[i, q, 2]
    nl = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if nl < 1e-6:
        return  # already constrained
    q = count[i]
    normal[i, q, 0], normal[i, q, 1], normal[i, q, 2] = n0 / nl, n1 / nl, n2 / nl
    target[i, 0] += dvn * n0 / nl
    target[i, 1] += dvn * n1 / nl
    target[i, 2] += dvn * n2 / nl
    count[i] = q + 1


@njit(inline="always")
def _friction(i, count, target, fric, limit, f, r0, r1, r2, vn, fn, n0, n1, n2, m, h):
    t0, t1, t2 = r0 - vn * n0, r1 - vn * n1, r2 - vn * n2  # tangential relative velocity
    s0 = -(f[i, 0] - fn * n0) - t0 * m / h
    s1 = -(f[i, 1] - fn * n1) - t1 * m / h
    s2 = -(f[i, 2] - fn * n2) - t2 * m / h
    sl = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    if sl <= limit:  # sticks: the whole relative velocity goes
        target[i, 0] -= t0
        target[i, 1] -= t1
        target[i, 2] -= t2
        count[i] = 3
        return
    w = limit / sl
    fric[i, 0] += w * s0
    fric[i, 1] += w * s1
    fric[i, 2] += w * s2


@njit(inline="always")
def _bounce(i, v, kr, mu, r0, r1, r2, vn, n0, n1, n2):
    t0, t1, t2 = r0 - vn * n0, r1 - vn * n1, r2 - vn * n2
    tl = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    scale = max(0.0, 1.0 - mu * (1.0 + kr) * (-vn) / tl) if tl > 0.0 else 1.0
    dn = -(1.0 + kr) * vn
    v[i, 0] += dn * n0 - (1.0 - scale) * t0
    v[i, 1] += dn * n1 - (1.0 - scale) * t1
    v[i, 2] += dn * n2 - (1.0 - scale) * t2


@njit
def add_impacts(col, x0, v0, dv, inv_mass, t, h, count, normal, target):
    """Constrain every particle whose position after the step, x0 + h (v0 + dv), is inside
    a collider to reach its surface at the step's end (the normal and the distance taken
    at x0, the start), unless it comes in faster than the bounce threshold on a collider
    with restitution. Returns how many directions were added (0: the solve stands)."""
    kinds = col.col_kind
    added = 0
    for i in range(x0.shape[0]):
        if inv_mass[i] == 0.0 or count[i] >= 3 or col.col_skip[0] <= i < col.col_skip[1]:
            continue
        p0 = x0[i, 0] + h * (v0[i, 0] + dv[i, 0])
        p1 = x0[i, 1] + h * (v0[i, 1] + dv[i, 1])
        p2 = x0[i, 2] + h * (v0[i, 2] + dv[i, 2])
        for k in range(kinds.shape[0]):
            d1 = point_distance(kinds, col.col_geom, col.col_geom2, col.col_key_ptr, col.col_key_t, col.col_key_x, k,
                                p0, p1, p2, t + h)[0]
            if d1 >= 0.0:
                continue
            d, n0, n1, n2, w0, w1, w2 = point_distance(kinds, col.col_geom, col.col_geom2, col.col_key_ptr,
                                                       col.col_key_t, col.col_key_x, k, x0[i, 0], x0[i, 1],
                                                       x0[i, 2], t)
            vn0 = (v0[i, 0] - w0) * n0 + (v0[i, 1] - w1) * n1 + (v0[i, 2] - w2) * n2
            if vn0 < -col.col_bounce[k] and col.col_kr[k] > 0.0:
                continue  # a bouncing impact: the collision response reflects it at its time
            before = count[i]
            _add_direction(i, count, normal, target, n0, n1, n2, -vn0 - max(d, 0.0) / h)
            added += count[i] - before
            if count[i] >= 3:
                break
    return added
