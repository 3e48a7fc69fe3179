"""Implicit integrators over the forces' Jacobian blocks (``linalg``): they use State and
the element blocks every force writes, never a force itself.

``ImplicitEuler``: backward Euler solved to a tolerance, as the minimisation of the
incremental potential (Gast, Schroeder, Stomakhin, Jiang & Teran 2015, "Optimization
Integrator for Large Time Steps"; Martin et al. 2011). With dv = v1 - v0 and
x1 = x0 + h (v0 + dv), the step is the minimiser of

    Psi(dv) = 1/2 dv^T M dv + Phi(x1) + h/2 v1^T C v1 - h f_np . v1

(Phi the potential, C the damping, f_np the other forces, frozen within a line search):
its gradient M dv - h f(x1, v1) vanishes exactly at the backward Euler step. Each Newton
iteration solves (M + h C + h^2 K) delta = h f(x1, v1) - M dv by PCG, with K each
force's positive semi-definite stiffness, and backtracks along delta until Psi decreases
(Armijo). Converged when |h f - M dv| <= tol times the step's first residual (at least
its gravity impulse h g |m|). Order 1, unconditionally stable, and a step cannot create
energy where backward Euler does not.

``BaraffWitkin``: the same system linearised once, one Newton step without a line search
(Baraff & Witkin 1998, "Large Steps in Cloth Simulation", section 3): cheaper, and more
strongly damped than backward Euler itself (the error grows with stiffness x h^2).

``Selle``: the semi-implicit springs of Selle, Lentine & Fedkiw 2008; see its docstring.

Contact is part of every solve (``hairsim.contact``): particles resting on a collider
are velocity constraints of the CG filter, with Coulomb friction decided from the
constraints' solved normal impulses (``contact.friction``). All three report
CG iterations, the final relative residual, the capped solves and Newton iterations.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._jit import njit
from .. import contact
from ..forces.protocol import each_accumulate, each_jacobian
from ..linalg import pcg
from .line_search import line_search, rounding_floor
from .protocol import CAPPED, ITERATIONS, NEWTON, RESIDUAL, register

PRECONDITIONERS = pcg.PRECONDITIONERS
G_SCALE = 9.81  # m/s^2: the gravity impulse h g |m| is the smallest residual scale a step is held to
CONTACT_ROUNDS = 4  # solves repeated with the particles that would end inside a collider
FRICTION_ROUNDS = 2  # solves repeated with the friction decided (contact.friction)


class ImplicitParams(NamedTuple):
    tol: float  # relative residual: of each CG solve, or of the Newton iterations
    max_iterations: int  # CG iterations per solve
    newton: int  # Newton iterations at most (implicit_euler); 0: one linearised step
    selle: bool  # two frozen-direction half steps instead of one backward Euler step
    plan: pcg.Plan
    halvings: int  # levels of the energy check's step halving (integrators.protocol)


class ImplicitWork(NamedTuple):
    f: np.ndarray  # (n, 3) forces
    rhs: np.ndarray
    ap: np.ndarray
    dv: np.ndarray  # (n, 3) warm start: the last solution of the first solve
    dv2: np.ndarray  # and of the second (Selle)
    x0: np.ndarray  # (n, 3) the state at the step's start (Newton)
    v0: np.ndarray
    fpos: np.ndarray  # (n, 3) the forces at zero velocity (Newton's line search)
    xt: np.ndarray  # (n, 3) the line search's trial positions
    delta: np.ndarray  # (n, 3) the Newton direction
    zero: np.ndarray  # (n, 3) zeros
    wall: np.ndarray  # (n, 3) the velocity of the collider each particle rests on
    mu: np.ndarray  # (n,) its friction coefficient
    fric: np.ndarray  # (n, 3) the sliding friction forces
    normals: np.ndarray  # (n,) int64 the friction decisions (contact.friction)
    target: np.ndarray  # (n, 3) velocity change the contacts prescribe
    count: np.ndarray  # (n,) int64 constrained directions per particle
    normal: np.ndarray  # (n, 3, 3) the constrained directions
    cg: pcg.Work


@njit
def _forces(forces, colliders, flags, work, x, v, m, inv_mass, t, h, with_contacts):
    """work.f = the forces at (x, v, t); ``with_contacts``: find the contacts at this
    state first."""
    f = work.f
    f[:] = 0.0
    each_accumulate(forces, x, v, m, t, f)
    if flags.has_colliders:
        if with_contacts:
            contact.begin(colliders, x, v, f, inv_mass, t, h, work.count, work.normal, work.target, work.wall,
                          work.mu, work.fric, work.normals)
        f += work.fric  # zero after begin: the sliding friction Newton's later iterates carry


@njit
def _record(stats, it, residual, capped):
    stats[ITERATIONS] += it
    stats[RESIDUAL] = max(stats[RESIDUAL], residual)
    if capped:
        stats[CAPPED] += 1


@njit
def _linear(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, hb, hk, dv, stats, moves):
    """Solve (M + hb C + hk K) dv = hb f - hk K v at (x, v, t), K along the spring
    directions only for Selle, with the contacts found at (x, v); dv is the warm start and
    the result. ``moves``: the positions follow as x + h (v + dv), and particles that would
    end inside a collider are constrained to its surface and the system solved again."""
    free = inv_mass > 0.0
    _forces(forces, colliders, flags, work, x, v, m, inv_mass, t, hb, True)
    each_jacobian(forces, x, v, m, t, blocks)
    if integ.selle:
        blocks.pair_kx[:] = 0.0  # the paper's spring force: stiffness along d only
    pcg.product(blocks, m, False, hk, 0.0, v, work.ap, integ.plan)
    base, rhs, target = work.fpos, work.rhs, work.target
    for i in range(x.shape[0]):
        for c in range(3):
            base[i, c] = (hb * work.f[i, c] - work.ap[i, c]) if free[i] else 0.0
    h = 2.0 * hb if integ.selle else hb
    rounds, friction_rounds = 0, 0
    while True:
        rhs[:] = base
        if flags.has_colliders:  # the constrained part of dv is known: solve for the rest
            pcg.product(blocks, m, True, hk, hb, target, work.ap, integ.plan)
            rhs -= work.ap
        it, residual = pcg.solve(blocks, m, hk, hb, free, rhs, dv, integ.tol, integ.max_iterations, integ.plan,
                                 work.cg, work.count, work.normal)
        _record(stats, it, residual, it >= integ.max_iterations and residual > integ.tol)
        if not flags.has_colliders:
            break
        dv += target
        if moves and rounds < CONTACT_ROUNDS and contact.add_impacts(colliders, x, v, dv, inv_mass, t, h,
                                                                     work.count, work.normal, target, work.wall,
                                                                     work.mu) > 0:
            rounds += 1
            continue
        if friction_rounds == FRICTION_ROUNDS:
            break
        friction_rounds += 1  # the constraints' impulse A dv - b decides the friction
        impulse = work.ap
        pcg.product(blocks, m, True, hk, hb, dv, impulse, integ.plan)
        impulse -= base
        if contact.friction(work.count, work.normals, work.normal, target, work.wall, work.mu, impulse, v, dv,
                            inv_mass, hb, work.fric, base, hb) == 0:
            break
    return free


@njit
def _move(x, v, x0, v0, dv, free, h):
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                v[i, c] = v0[i, c] + dv[i, c]
                x[i, c] = x0[i, c] + h * v[i, c]


@njit
def _newton(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    """Backward Euler from (x, v) at t to t + h, Newton on the incremental potential."""
    free = inv_mass > 0.0
    x0, v0, dv, g, delta = work.x0, work.v0, work.dv, work.rhs, work.delta
    # the contacts (fast impacts bounce: v changes), and the residual scale: the step's
    # impulse h |f| at its start, at least its gravity impulse h g |m|
    _forces(forces, colliders, flags, work, x, v, m, inv_mass, t, h, True)
    x0[:] = x
    v0[:] = v
    m2 = 0.0
    for i in range(x.shape[0]):
        if free[i]:
            m2 += m[i] * m[i]
            for c in range(3):
                g[i, c] = work.f[i, c]
        else:
            g[i, 0] = g[i, 1] = g[i, 2] = 0.0
    pcg.apply_filter(work.count, work.normal, g)
    ref = h * max(G_SCALE * np.sqrt(m2), np.sqrt(pcg.dot(g, g, free)))
    if flags.has_colliders:
        pcg.apply_filter(work.count, work.normal, dv)
        dv += work.target
    floor, residual, converged, rounds, it, budget = 0.0, 0.0, False, 0, 0, integ.newton
    friction_rounds = 0
    while True:
        _move(x, v, x0, v0, dv, free, h)
        _forces(forces, colliders, flags, work, x, v, m, inv_mass, t + h, h, False)
        for i in range(x.shape[0]):
            for c in range(3):
                g[i, c] = (h * work.f[i, c] - m[i] * dv[i, c]) if free[i] else 0.0
        pcg.apply_filter(work.count, work.normal, g)
        gn = np.sqrt(pcg.dot(g, g, free))
        residual = gn / ref
        converged = gn <= max(integ.tol * ref, floor)
        if converged or it == budget:
            if not flags.has_colliders:
                break
            if rounds == CONTACT_ROUNDS or contact.add_impacts(colliders, x0, v0, dv, inv_mass, t, h, work.count,
                                                               work.normal, work.target, work.wall, work.mu) == 0:
                # the constraints' impulse M dv - h f decides the friction, only at a solution
                if not converged or friction_rounds == FRICTION_ROUNDS:
                    break
                friction_rounds += 1
                for i in range(x.shape[0]):
                    for c in range(3):
                        work.ap[i, c] = m[i] * dv[i, c] - h * work.f[i, c]
                if contact.friction(work.count, work.normals, work.normal, work.target, work.wall, work.mu,
                                    work.ap, v0, dv, inv_mass, h, work.fric, work.ap, 0.0) == 0:
                    break
            else:
                rounds += 1
            # solve again with the new contacts or friction, with a fresh budget of iterations
            budget = it + integ.newton
            pcg.apply_filter(work.count, work.normal, dv)
            dv += work.target
            continue
        each_jacobian(forces, x, v, m, t + h, blocks)
        floor = rounding_floor(blocks, x, h)
        eta = min(0.5 * integ.tol * ref / gn, 0.5)
        delta[:] = 0.0
        cg_it, _ = pcg.solve(blocks, m, h * h, h, free, g, delta, eta, integ.max_iterations, integ.plan, work.cg,
                             work.count, work.normal)
        stats[ITERATIONS] += cg_it
        stats[NEWTON] += 1
        alpha = line_search(forces, blocks, work, x, m, t + h, h, free, integ.plan)
        dv += alpha * delta
        it += 1
    stats[RESIDUAL] = max(stats[RESIDUAL], residual)
    if not converged:
        stats[CAPPED] += 1


@njit(inline="always")
def _step(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    if integ.newton > 0:
        _newton(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats)
        return
    # one linearised step; Selle: 1. the velocity half step at x0
    hb, hk = (0.5 * h, 0.5 * h * h) if integ.selle else (h, h * h)
    dv = work.dv
    free = _linear(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, hb, hk, dv, stats, True)
    # the positions with the new (Selle: half-step) velocity; limits, scripts and
    # collisions then adjust both
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                v[i, c] += dv[i, c]
                x[i, c] += h * v[i, c]


@njit(inline="always")
def _finish(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, h, stats):
    if not integ.selle:
        return
    # Selle 3. the velocity update: the second half step at x1
    dv = work.dv2
    free = _linear(integ, forces, colliders, blocks, flags, work, x, v, m, inv_mass, t, 0.5 * h, 0.5 * h * h, dv,
                   stats, False)
    for i in range(x.shape[0]):
        if free[i]:
            for c in range(3):
                v[i, c] += dv[i, c]


@njit(inline="always")
def _halvings(integ):
    return integ.halvings


register(ImplicitParams, _step, _finish, _halvings)


class ImplicitEuler:
    """Backward Euler solved to a tolerance by Newton on the incremental potential, with a
    line search (Gast et al. 2015). Order 1.

    ``tol`` is the Newton residual relative to the step's first (at least its gravity
    impulse), ``newton_iterations`` its limit; ``max_iterations`` caps each CG solve.
    ``preconditioner`` is "band" (the block-banded Cholesky of ``linalg.band``: exact for
    hair strands, block Jacobi plus the near couplings elsewhere), "jacobi", or "auto"
    (the default): the band where it holds every coupling (hair, chains), else Jacobi
    (cloth and volumes, where the partial band measured 2x slower per frame for the same
    iterations).

    ``halvings``: how many times the frame driver may halve a substep that would gain
    energy (``integrators.protocol``); 0 for this solver by default, whose line search
    already keeps each step from raising the incremental potential.
    """

    name, order, explicit = "implicit_euler", 1, False
    source = "Gast et al. 2015, Optimization Integrator for Large Time Steps (backward Euler, Newton + line search)"
    _selle = False
    _newton = True
    default_halvings = 0
    MAX_HALVINGS = 10

    def __init__(self, tol: float = 1e-4, max_iterations: int = 200, preconditioner: str = "auto",
                 newton_iterations: int = 20, halvings: int | None = None):
        halvings = self.default_halvings if halvings is None else int(halvings)
        if not (0 < tol < 1) or max_iterations < 1 or newton_iterations < 1:
            raise ValueError(f"{self.name} needs 0 < tol < 1, max_iterations >= 1 and newton_iterations >= 1")
        if not 0 <= halvings <= self.MAX_HALVINGS:
            raise ValueError(f"{self.name} needs 0 <= halvings <= {self.MAX_HALVINGS}")
        self.halvings = halvings
        if preconditioner not in PRECONDITIONERS:
            raise ValueError(f"unknown preconditioner {preconditioner!r}; expected one of {', '.join(PRECONDITIONERS)}")
        self.tol, self.max_iterations = float(tol), int(max_iterations)
        self.newton_iterations = int(newton_iterations)
        self.preconditioner = preconditioner

    def pack(self, model, n: int) -> ImplicitParams:
        """The parameters and the preconditioner's plan for the model's couplings."""
        return ImplicitParams(self.tol, self.max_iterations, self.newton_iterations if self._newton else 0,
                              self._selle, pcg.plan(model.blocks, n, self.preconditioner), self.halvings)

    def workspace(self, model, n: int) -> ImplicitWork:
        z = lambda: np.zeros((n, 3))  # noqa: E731
        return ImplicitWork(z(), z(), z(), z(), z(), z(), z(), z(), z(), z(), z(), z(), np.zeros(n), z(),
                            np.zeros(n, np.int64), z(), np.zeros(n, np.int64), np.zeros((n, 3, 3)),
                            pcg.workspace(n))


class BaraffWitkin(ImplicitEuler):
    """Backward Euler linearised once: one Newton step, PCG (Baraff & Witkin 1998). Order 1.
    ``tol`` is the CG's relative residual. Cheaper than ``implicit_euler`` and more
    strongly damped than backward Euler: a 90 degree pendulum on a spring of
    ks/m = 1e6 s^-2 at h = 1/60 swings to 21 degrees where backward Euler reaches 73.
    A linearised step can still create energy where stiff elements turn fast (their
    frozen directions; measured: a human hair released horizontally at 1/60 gains half
    its drop energy in two steps), so by default the frame driver halves such a
    substep, up to 4 times (``halvings``)."""

    name = "baraff_witkin"
    source = "Baraff & Witkin 1998, Large Steps in Cloth Simulation, section 3"
    _newton = False
    default_halvings = 4


class Selle(BaraffWitkin):
    """Semi-implicit springs of Selle, Lentine & Fedkiw 2008 ("A Mass Spring Model for Hair
    Simulation", section 4), in the update order of their time integration (after Bridson,
    Marino & Fedkiw 2003): velocity half step, positions, velocity update.

    The paper's spring force freezes the direction d at the current positions and looks a
    full step ahead along it, F = ks (r - L) d + (h ks + kd) ((v_j - v_i) . d) d, linear in
    the unknown velocity. Each velocity update is then one SPD system for any stiffness,
    (M + h/2 D + h^2/2 K) dv = h/2 (f - h K v) with K = sum ks d d^T, D = sum kd d d^T
    (altitude springs alike along their gradient), solved by the PCG:

    1. v_h = v0 + h/2 M^-1 F(x0, v_h)   (directions frozen at x0)
    2. x1 = x0 + h v_h, then strain limits, scripted particles and collisions
    3. v1 = v_h + h/2 M^-1 F(x1, v1)   (directions frozen at x1)

    On a linear spring of frequency w the step's spectral radius is 1/(1 + h^2 w^2/2): it
    damps stiff modes (-> 0 as h w -> inf, like backward Euler), so no stiffness is too
    stiff; the step is bounded instead by how far the frozen directions rotate in it. Order
    1. Two variants measured while building this and rejected: looking half a step ahead
    (h^2/4) leaves a mode that flips sign each step undamped, and the extrapolation
    v1 = 2 v_h - v0 (trapezoidal) pumps energy into stiff rotating springs; both gain
    energy without bound on a swinging stiff chain.

    The frozen directions leave the tension's transverse stiffness and the altitude
    terms' curvature explicit, so a stiff, light, loaded strand can gain energy at large
    steps (measured: a human hair released horizontally at 1/60, one step per frame,
    rose 1.07x its drop energy by frame 13 and 450x by frame 110). The frame driver's
    energy check (``halvings``, 4 by default) halves such substeps: with it the same
    swing never rises above its start (tests/integrators/test_selle.py).
    """

    name, order = "selle", 1
    source = "Selle, Lentine & Fedkiw 2008, A Mass Spring Model for Hair Simulation, section 4"
    _selle = True
