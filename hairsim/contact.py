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
the displacement back into stiff strands.

Coulomb friction is decided from a solve and enforced by the next (Bridson, Fedkiw &
Anderson 2002, section 7.2, inside the implicit step): the normal impulse J_N of a
constrained particle is what the constraint added to its momentum, the solved system's
residual A dv - b along its normals. A particle that the tangential impulse mu J_N could
stop within the step (m |u_T| <= mu J_N, u_T its tangential velocity after the solve,
relative to the collider) sticks: its tangential directions are constrained to the
collider's velocity too. The others slide under the constant force mu J_N / h against u_T.
The system is solved again with these; then a particle held by a tangential reaction
beyond mu J_N slides, a sliding one the friction turned round sticks, and a contact whose
constraint pulls lets go, for one more solve. A friction force sized from the forces at
the step's start instead (the first version) was mostly cancelled by the implicit solve
for stiff, light hair, over-corrected and did positive work at any step; a velocity
filter after the solve moved stiff strands off the positions their springs were solved
for.

The collision response after the substep (``collide.collide``) still runs for every
particle and keeps the no-tunnelling guarantee; after these solves it has nothing left
to do but rounding.
"""

from __future__ import annotations

import numpy as np

from ._jit import njit
from .collide import point_distance


@njit
def begin(col, x, v, f, inv_mass, t, h, count, normal, target, wall, mu, fric, normals):
    """Bounce the fast impacts (v changes), then fill count (n,), normal (n, 3, 3)
    orthonormal constrained directions, target (n, 3) the velocity change along them, and
    for friction wall (n, 3) the velocity of the collider a particle rests on and mu (n,)
    its friction coefficient (0: none), from the state (x, v) at time t and the total force
    f without contact; the sliding friction fric (n, 3) starts at zero and ``normals``
    (n,), the friction decisions' record, at 0 (undecided)."""
    kinds = col.col_kind
    for i in range(x.shape[0]):
        count[i] = 0
        normals[i] = 0
        mu[i] = 0.0
        for c in range(3):
            target[i, c] = 0.0
            wall[i, c] = 0.0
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
            _add_contact(i, count, normal, target, wall, mu, n0, n1, n2, -vn, w0, w1, w2, col.col_mu[k])


@njit(inline="always")
def _add_contact(i, count, normal, target, wall, mu, n0, n1, n2, dvn, w0, w1, w2, mu_k):
    """Constrain the direction n (orthogonalised against the earlier ones) to the velocity
    change dvn along it; the first contact of a particle names its wall velocity w and
    friction coefficient."""
    if count[i] == 0:
        wall[i, 0], wall[i, 1], wall[i, 2] = w0, w1, w2
        mu[i] = mu_k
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


@njit
def friction(count, normals, normal, target, wall, mu, impulse, v, dv, inv_mass, h, fric, base, scale):
    """One round of friction decisions after a solve (see the module docstring): ``impulse``
    (n, 3) the momentum the constraints added, dv the solved velocity change, h the solve's
    impulse time (force -> impulse). Sticking particles get all three directions
    constrained (count 3; ``normals`` keeps how many of them are normals, 0 before a
    particle's first decision); sliding ones the force fric (n, 3), whose change times
    ``scale`` is added to ``base`` (the linear solves' right-hand side; 0 for Newton, which
    adds fric to its forces). Returns how many particles changed."""
    changed = 0
    for i in range(v.shape[0]):
        if count[i] == 0 or mu[i] == 0.0 or inv_mass[i] == 0.0:
            continue
        first = normals[i] == 0
        if first:
            normals[i] = count[i]
        nn = normals[i]
        j0, j1, j2 = impulse[i, 0], impulse[i, 1], impulse[i, 2]
        if j0 * normal[i, 0, 0] + j1 * normal[i, 0, 1] + j2 * normal[i, 0, 2] <= 0.0:
            # the constraint pulled: the contact lets go (Baraff & Witkin 1998, section 5.3),
            # with no friction to hold it or slow it
            count[i] = 0
            normals[i] = 0
            target[i, 0] = target[i, 1] = target[i, 2] = 0.0
            _set_fric(i, fric, base, scale, 0.0, 0.0, 0.0)
            changed += 1
            continue
        u0, u1, u2 = v[i, 0] + dv[i, 0] - wall[i, 0], v[i, 1] + dv[i, 1] - wall[i, 1], v[i, 2] + dv[i, 2] - wall[i, 2]
        jn2 = 0.0
        for q in range(nn):  # split the impulse and the velocity into normal and tangential parts
            a0, a1, a2 = normal[i, q, 0], normal[i, q, 1], normal[i, q, 2]
            jq = j0 * a0 + j1 * a1 + j2 * a2
            jn2 += jq * jq
            j0, j1, j2 = j0 - jq * a0, j1 - jq * a1, j2 - jq * a2
            uq = u0 * a0 + u1 * a1 + u2 * a2
            u0, u1, u2 = u0 - uq * a0, u1 - uq * a1, u2 - uq * a2
        limit = mu[i] * np.sqrt(jn2)
        if count[i] > nn:  # stuck: does the wall hold it within the cone?
            jt = np.sqrt(j0 * j0 + j1 * j1 + j2 * j2)
            if jt > limit:  # no: it slides, the friction along the reaction it needed
                _release(i, nn, count, normal, target)
                w = limit / (jt * h)
                _set_fric(i, fric, base, scale, w * j0, w * j1, w * j2)
                changed += 1
            continue
        ut = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        m = 1.0 / inv_mass[i]
        f0, f1, f2 = fric[i, 0], fric[i, 1], fric[i, 2]
        if first and m * ut > limit:  # slides against u_T
            w = -limit / (ut * h)
            _set_fric(i, fric, base, scale, w * u0, w * u1, w * u2)
            changed += 1
        elif first or u0 * f0 + u1 * f1 + u2 * f2 > 0.0:  # stops within the step, or the friction turned it
            _stick(i, count, normal, target, v, wall)
            _set_fric(i, fric, base, scale, 0.0, 0.0, 0.0)
            changed += 1
    return changed


@njit(inline="always")
def _set_fric(i, fric, base, scale, f0, f1, f2):
    base[i, 0] += scale * (f0 - fric[i, 0])
    base[i, 1] += scale * (f1 - fric[i, 1])
    base[i, 2] += scale * (f2 - fric[i, 2])
    fric[i, 0], fric[i, 1], fric[i, 2] = f0, f1, f2


@njit(inline="always")
def _stick(i, count, normal, target, v, wall):
    """Constrain the remaining directions too: the velocity after the step is the wall's
    (the normal targets, which may also close a gap, stay)."""
    r0, r1, r2 = wall[i, 0] - v[i, 0], wall[i, 1] - v[i, 1], wall[i, 2] - v[i, 2]
    for q in range(count[i]):
        a = r0 * normal[i, q, 0] + r1 * normal[i, q, 1] + r2 * normal[i, q, 2]
        r0, r1, r2 = r0 - a * normal[i, q, 0], r1 - a * normal[i, q, 1], r2 - a * normal[i, q, 2]
    target[i, 0] += r0
    target[i, 1] += r1
    target[i, 2] += r2
    for e in range(3):  # complete the basis with the axes, orthogonalised
        if count[i] >= 3:
            break
        n0, n1, n2 = (1.0 if e == 0 else 0.0), (1.0 if e == 1 else 0.0), (1.0 if e == 2 else 0.0)
        for q in range(count[i]):
            a = n0 * normal[i, q, 0] + n1 * normal[i, q, 1] + n2 * normal[i, q, 2]
            n0, n1, n2 = n0 - a * normal[i, q, 0], n1 - a * normal[i, q, 1], n2 - a * normal[i, q, 2]
        nl = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if nl > 0.5:
            q = count[i]
            normal[i, q, 0], normal[i, q, 1], normal[i, q, 2] = n0 / nl, n1 / nl, n2 / nl
            count[i] = q + 1


@njit(inline="always")
def _release(i, nn, count, normal, target):
    """Undo ``_stick``: only the first nn (normal) directions stay constrained."""
    t0, t1, t2 = target[i, 0], target[i, 1], target[i, 2]
    for q in range(nn, count[i]):
        a = t0 * normal[i, q, 0] + t1 * normal[i, q, 1] + t2 * normal[i, q, 2]
        target[i, 0] -= a * normal[i, q, 0]
        target[i, 1] -= a * normal[i, q, 1]
        target[i, 2] -= a * normal[i, q, 2]
    count[i] = nn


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
def add_impacts(col, x0, v0, dv, inv_mass, t, h, count, normal, target, wall, mu):
    """Constrain every particle whose position after the step, x0 + h (v0 + dv), is inside
    a collider to reach its surface at the step's end (the normal and the distance taken
    at x0, the start), unless it comes in faster than the bounce threshold on a collider
    with restitution (wall, mu as in ``begin``). Returns how many directions were added
    (0: the solve stands)."""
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
            _add_contact(i, count, normal, target, wall, mu, n0, n1, n2, -vn0 - max(d, 0.0) / h, w0, w1, w2,
                         col.col_mu[k])
            added += count[i] - before
            if count[i] >= 3:
                break
    return added
