"""Integrators, chosen by name: the one registry that the scene schema, the docs and the
stable-step estimate read. Each states its order and cites its source."""

from __future__ import annotations

from .implicit import BaraffWitkin, ImplicitEuler, Selle
from .protocol import run_frame
from .runge_kutta import RK4, ExplicitEuler, Midpoint
from .symplectic import SymplecticEuler, VelocityVerlet

INTEGRATORS = {cls.name: cls for cls in (ExplicitEuler, Midpoint, RK4, SymplecticEuler, VelocityVerlet,
                                         ImplicitEuler, BaraffWitkin, Selle)}
IMPLICIT = tuple(name for name, cls in INTEGRATORS.items() if not cls.explicit)


def get(name: str, **options):
    """A new integrator instance by name (``options``: the implicit ones' tol,
    max_iterations, preconditioner); ValueError naming the choices otherwise."""
    try:
        cls = INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; expected one of {', '.join(INTEGRATORS)}") from None
    return cls(**options)


__all__ = ["INTEGRATORS", "IMPLICIT", "get", "run_frame", "ImplicitEuler", "BaraffWitkin", "Selle", "ExplicitEuler",
           "Midpoint", "RK4", "SymplecticEuler", "VelocityVerlet"]
