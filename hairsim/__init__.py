"""hairsim: mass-spring particle systems for hair, cloth and soft volumes.

Witkin's particle dynamics (a State, force objects, and a System behind the solver
interface dim / get_state / set_state / derivative), with njit kernels.

``State`` and ``System`` load on first use, so that ``hairsim --help`` (and an
interrupt while the command line starts) does not wait for numba.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hairsim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"

__all__ = ["State", "System", "__version__"]


def __getattr__(name):
    if name == "State":
        from .state import State

        return State
    if name == "System":
        from .system import System

        return System
    raise AttributeError(f"module 'hairsim' has no attribute {name!r}")
