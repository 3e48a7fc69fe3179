"""hairsim: mass-spring particle systems for hair, cloth and soft volumes.

Witkin's particle dynamics (a State, force objects, and a System behind the solver
interface dim / get_state / set_state / derivative), with njit kernels.

``State``, ``System`` and ``__version__`` load on first use, so that the command line
starts at once (and an interrupt while it starts is handled by it, not by an import).
"""

__all__ = ["State", "System", "__version__"]


def __getattr__(name):
    if name == "State":
        from .state import State

        return State
    if name == "System":
        from .system import System

        return System
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            return version("hairsim")
        except PackageNotFoundError:  # running from a source tree without installation
            return "0+unknown"
    raise AttributeError(f"module 'hairsim' has no attribute {name!r}")
