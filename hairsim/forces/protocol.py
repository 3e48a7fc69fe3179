"""What a force provides (Witkin: force objects are black boxes that add their share),
and the generic njit verbs through which the solvers reach it.

A force is one module. It defines

* a frozen dataclass of arrays (its parameters, each documented with shape and unit),
  whose ``pack(offsets)`` returns a ``NamedTuple`` of arrays, the form njit code sees;
  ``blocks()`` names its Jacobian elements (``{"pair": (m, 2) indices}`` and so on,
  see ``hairsim.linalg.blocks``), ``conservative`` says whether ``energy`` is its whole
  potential;
* njit kernels taking that NamedTuple first, registered here with ``register``:
  ``accumulate`` (add the force into f), ``energy`` (its potential), ``jacobian`` (write
  its K = -df/dx and C = -df/dv element rows) and, optionally, ``acceleration`` (a
  uniform field: gravity) and ``fused_kick_drift`` (a force that can update the particles
  in the same pass that gathers it: large spring sets under symplectic Euler).

The verbs below dispatch on the packed type when a caller is compiled, so the solvers,
the preconditioners and the stable-step estimate never name a force, and a new force
touches no other file (its scene key aside). The loops over all forces (``each_*``) are
written out at compile time as straight-line code, one call per force with a literal
index (``straight``): a loop with a call per force (``literal_unroll``) or a recursion over
the tuple's tail passes the forces' arrays through call boundaries, whose reference
counting cost small systems more than their arithmetic.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba.extending import overload

from .._jit import OVERLOAD_OPTIONS, Dispatch, njit
from ..linalg.blocks import allocate

ACCUMULATE = Dispatch("accumulate")
ENERGY = Dispatch("energy")
JACOBIAN = Dispatch("jacobian")
ACCELERATION = Dispatch("acceleration")
FUSED = Dispatch("fused_kick_drift")


class Force(Protocol):
    """What ``System`` needs of a force object. Built-in forces also have ``pack`` and
    ``blocks``; any other object with these two methods runs through Python (slower, and
    treated explicitly by the implicit integrators)."""

    conservative: bool

    def accumulate(self, x: np.ndarray, v: np.ndarray, t: float, f: np.ndarray) -> None: ...

    def energy(self, x: np.ndarray, t: float = 0.0) -> float: ...


def register(cls, accumulate, energy=None, jacobian=None, acceleration=None, fused_kick_drift=None) -> None:
    """Register the njit kernels of a packed force type ``cls`` (a NamedTuple class).

    Signatures (``force`` is an instance of ``cls``; x, v, f (n, 3); m (n,) masses):
    accumulate(force, x, v, m, t, f); energy(force, x, m, t) -> float;
    jacobian(force, x, v, m, t, blocks); acceleration(force) -> (ok, ax, ay, az);
    fused_kick_drift(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h) (called only for a
    force whose Python-side ``fuses`` is true).
    Missing ones mean: no potential, no Jacobian (treated explicitly), not a uniform
    acceleration, no fused update.
    """
    for table, fn in ((ACCUMULATE, accumulate), (ENERGY, energy), (JACOBIAN, jacobian),
                      (ACCELERATION, acceleration), (FUSED, fused_kick_drift)):
        if fn is not None:
            table.register(cls, fn)


def _known(force):
    if not ACCUMULATE.knows(force):
        raise TypeError(f"{force} is not a registered packed force type")


def accumulate(force, x, v, m, t, f):
    """Add ``force`` into the accumulator f (njit verb)."""


def energy(force, x, m, t):
    """The potential of ``force`` [J] (njit verb; 0 for dissipative forces)."""


def jacobian(force, x, v, m, t, blocks):
    """Write the K and C element rows of ``force`` at (x, v, t) (njit verb)."""


def acceleration(force):
    """(True, a) for a uniform acceleration field a [m/s^2], else (False, 0) (njit verb)."""


def fused_kick_drift(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h):
    """Symplectic Euler's kick and drift in the same pass that gathers ``force``:
    v += h/m (m a + [f] + force), x += h v (njit verb)."""


@overload(accumulate, inline="always", jit_options=OVERLOAD_OPTIONS)
def _accumulate(force, x, v, m, t, f):
    _known(force)
    fn = ACCUMULATE.find(force)

    def impl(force, x, v, m, t, f):
        fn(force, x, v, m, t, f)

    return impl


@overload(energy, inline="always", jit_options=OVERLOAD_OPTIONS)
def _energy(force, x, m, t):
    _known(force)
    fn = ENERGY.find(force)
    if fn is None:
        def zero(force, x, m, t):
            return 0.0

        return zero

    def impl(force, x, m, t):
        return fn(force, x, m, t)

    return impl


@overload(jacobian, inline="always", jit_options=OVERLOAD_OPTIONS)
def _jacobian(force, x, v, m, t, blocks):
    _known(force)
    fn = JACOBIAN.find(force)
    if fn is None:
        def none(force, x, v, m, t, blocks):
            pass

        return none

    def impl(force, x, v, m, t, blocks):
        fn(force, x, v, m, t, blocks)

    return impl


@overload(acceleration, inline="always", jit_options=OVERLOAD_OPTIONS)
def _acceleration(force):
    _known(force)
    fn = ACCELERATION.find(force)
    if fn is None:
        def none(force):
            return False, 0.0, 0.0, 0.0

        return none

    def impl(force):
        return fn(force)

    return impl


@overload(fused_kick_drift, inline="always", jit_options=OVERLOAD_OPTIONS)
def _fused(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h):
    _known(force)
    fn = FUSED.find(force)
    if fn is None:
        def none(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h):
            pass

        return none

    def impl(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h):
        fn(force, x, v, f, use_f, a0, a1, a2, m, inv_mass, h)

    return impl


# -- the loops over all forces (Witkin's derivative evaluation), unrolled -----------------
def straight(params: str, lines, names: dict):
    """A function ``impl(params)`` with the body ``lines`` (source lines, one statement or
    more per force), compiled with ``names`` as its globals: the loops over a force tuple
    as straight-line code, one verb call per force with a literal index. A recursion over
    the tuple's tail would pass (and reference-count) the remaining forces' arrays at
    every level, a per-substep cost that dominated small systems. Compiled against this
    file's name, so numba can cache the callers."""
    src = f"def impl({params}):\n" + "".join(f"    {line}\n" for line in lines) + "    return\n"
    scope = {}
    # __name__: numba rebuilds a cached function's environment from its module by name
    exec(compile(src, __file__, "exec"), {"__name__": __name__, **names}, scope)
    return scope["impl"]


def each_accumulate(forces, x, v, m, t, f):
    """Let every force of the tuple add its share to f, in order (njit)."""


def each_energy(forces, x, m, t):
    """The sum of the forces' potentials (njit): e_0 + (e_1 + (... + 0.0))."""


def each_jacobian(forces, x, v, m, t, blocks):
    """Let every force write its Jacobian rows (njit)."""


def each_accumulate_inline(forces, x, v, m, t, f):
    """``each_accumulate`` inlined into its caller (njit): symplectic Euler's substep, where
    one call passing every force's arrays costs a 32-particle strand a tenth of its
    substep. Elsewhere the call stays: inlining at every site of the implicit steps made
    their compilation minutes longer."""


def _unrolled(loop, verb, inline: str) -> None:
    """Register ``loop(forces, x, v, m, t, out)`` as ``verb`` on each force of the tuple, in
    order; ``inline`` as numba's overload option."""

    @overload(loop, inline=inline, jit_options=OVERLOAD_OPTIONS)
    def _loop(forces, x, v, m, t, out):
        return straight("forces, x, v, m, t, out", [f"verb(forces[{k}], x, v, m, t, out)" for k in range(len(forces))],
                        {"verb": verb})


_unrolled(each_accumulate, accumulate, "never")
_unrolled(each_accumulate_inline, accumulate, "always")
_unrolled(each_jacobian, jacobian, "never")


@overload(each_energy, jit_options=OVERLOAD_OPTIONS)
def _each_energy(forces, x, m, t):
    total = "0.0"
    for k in reversed(range(len(forces))):
        total = f"(energy(forces[{k}], x, m, t) + {total})"
    return straight("forces, x, m, t", [f"return {total}"], {"energy": energy})


@njit
def accumulate_all(forces, x, v, m, t, f):
    """Clear f and let every force add its share, in order."""
    f[:] = 0.0
    each_accumulate(forces, x, v, m, t, f)


@njit
def energy_all(forces, x, m, t):
    return each_energy(forces, x, m, t)


@njit
def jacobian_all(forces, x, v, m, t, blocks):
    each_jacobian(forces, x, v, m, t, blocks)


# -- Python-side use of a built-in force (tests, small tools): pack and run its kernels -----
@njit
def _accumulate_one(force, x, v, m, t, f):
    """Add one force's share into f (``accumulate_all`` of a 1-tuple would clear f)."""
    accumulate(force, x, v, m, t, f)


class Builtin:
    """Methods every built-in force shares: the Witkin force-object interface in Python
    (``accumulate``, ``energy``) and its Jacobian blocks, by packing the force and running
    the same njit kernels the solvers run. ``m`` (n,) are the particle masses [kg]
    (default 1); only mass-dependent forces read them."""

    conservative = True
    does_work = False  # can its non-potential part do positive work (wind, a moving target)
    velocity_dependent = False  # does the force read v (velocity Verlet re-evaluates it)
    uniform_acceleration = False  # the same acceleration on every particle (gravity)
    active = True  # False when it holds no elements (a fused pass may skip it)
    fuses = False  # can fuse symplectic Euler's update into its gather pass

    def blocks(self, n: int) -> dict:
        """Jacobian elements, {kind: (rows, arity) particle indices}; none by default."""
        return {}

    def _masses(self, x, m):
        return np.ones(x.shape[0]) if m is None else np.ascontiguousarray(m, dtype=np.float64)

    def accumulate(self, x, v, t, f, m=None):
        x = np.ascontiguousarray(x, dtype=np.float64)
        _accumulate_one(self.pack({}), x, np.ascontiguousarray(v, dtype=np.float64), self._masses(x, m), float(t), f)

    def energy(self, x, t=0.0, m=None):
        x = np.ascontiguousarray(x, dtype=np.float64)
        return float(energy_all((self.pack({}),), x, self._masses(x, m), float(t)))

    def jacobian(self, x, v, t=0.0, m=None):
        """This force's element blocks at (x, v, t) as ``linalg.blocks.Blocks``."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        rows = self.blocks(x.shape[0])
        b = allocate(rows.get("point", np.zeros(0, np.int64)), rows.get("pair", np.zeros((0, 2), np.int64)),
                     rows.get("rank", np.zeros((0, 4), np.int64)))
        jacobian_all((self.pack({}),), x, np.ascontiguousarray(v, dtype=np.float64), self._masses(x, m), float(t), b)
        return b


class Elements(Builtin):
    """A force made of elements on ``ARITY`` particles each (springs, altitude terms,
    tetrahedra): ``idx`` (m, ARITY) particle indices and one value per element of each
    of ``PER_ELEMENT`` (in the constructor's order; ``INTEGER`` among them are int64, the
    rest float64); ``DAMPING`` names the array whose positive entries make the force read v."""

    ARITY = 2
    PER_ELEMENT = ("rest", "ks", "kd")
    INTEGER = ()
    DAMPING = "kd"
    WHAT = "element"  # the element's name in error messages

    def _check_elements(self, signed=(), positive=()) -> np.ndarray:
        """Normalise ``idx`` to (m, ARITY) int64 and each float per-element array to (m,)
        float64 (scalars broadcast); each must be finite, and >= 0 unless ``signed``,
        > 0 if ``positive``. Returns idx."""
        idx = np.ascontiguousarray(self.idx, dtype=np.int64).reshape(-1, self.ARITY)
        object.__setattr__(self, "idx", idx)
        for name in self.PER_ELEMENT:
            a = np.asarray(getattr(self, name))
            if name in self.INTEGER:
                a = np.ascontiguousarray(np.broadcast_to(a, (idx.shape[0],)), dtype=np.int64)
            else:
                a = np.ascontiguousarray(np.broadcast_to(a.astype(np.float64), (idx.shape[0],))).copy()
                need = "finite" if name in signed else "finite and " + ("> 0" if name in positive else ">= 0")
                low = a > 0 if name in positive else (a >= 0 if name not in signed else True)
                if not np.all(np.isfinite(a) & low):
                    raise ValueError(f"{self.WHAT} {name} must be {need}")
            object.__setattr__(self, name, a)
        return idx

    @classmethod
    def concatenate(cls, parts):
        """One force holding the elements of ``parts`` (of this type), in order."""
        parts = list(parts)
        return cls(np.concatenate([p.idx for p in parts]).reshape(-1, cls.ARITY),
                   *(np.concatenate([getattr(p, name) for p in parts]) for name in cls.PER_ELEMENT))

    @property
    def m(self) -> int:
        return self.idx.shape[0]

    @property
    def active(self) -> bool:
        return self.m > 0

    @property
    def velocity_dependent(self) -> bool:
        return bool(np.any(getattr(self, self.DAMPING) > 0))
