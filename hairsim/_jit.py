"""The one place where numba flags are set.

Every kernel in hairsim is compiled through :func:`njit` (serial) or :func:`pnjit`
(``parallel=True``).  Policy:

* ``cache=True`` so that a second process starts without recompiling;
* ``error_model="numpy"`` so that a division by zero gives inf/nan (caught by the
  blow-up check) instead of raising inside a hot loop;
* ``fastmath=False``: results must be reproducible and IEEE-exact, and
  bit-identical at any ``NUMBA_NUM_THREADS``.

Parallel kernels only ever write to memory owned by the loop index (owner-computes
gather or graph colouring), never racing scatter-adds, so thread timing cannot change
a single bit of the result.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numba
import numpy as np


_RELATIVE = re.compile(r"^\s*from\s+(\.+)([\w.]*)\s+import\s+(.+)$", re.M)


def _local_imports(source: Path, package: Path) -> set[Path]:
    """The package's own files that ``source`` imports (relative imports only: the
    package never imports itself by absolute name)."""
    found = set()
    for dots, module, names in _RELATIVE.findall(source.read_text()):
        base = source.parent
        for _ in range(len(dots) - 1):
            base = base.parent
        if module:
            target = base.joinpath(*module.split("."))
            candidates = [target.with_suffix(".py"), target / "__init__.py"]
        else:  # ``from . import a, b``: the names are modules, or else attributes of the package
            modules = [base / f"{name.split()[0].strip('(),')}.py" for name in names.split(",")]
            candidates = modules if all(m.is_file() for m in modules) else modules + [base / "__init__.py"]
        found.update(c for c in candidates if c.is_file() and package in c.parents)
    return found


def kernel_sources(package: Path) -> list[Path]:
    """The files whose change can change compiled machine code: every module that
    defines kernels (imports this one) and everything those import from the package.
    The CLI, the runner, the scene reader and the renderer are not among them, so
    editing them keeps the kernel cache."""
    pending = [f for f in package.rglob("*.py") if "_jit import" in f.read_text()]
    pending.append(package / "_jit.py")
    closure: set[Path] = set()
    while pending:
        source = pending.pop()
        if source not in closure:
            closure.add(source)
            pending.extend(_local_imports(source, package))
    return sorted(closure)


def _cache_dir() -> str:
    """Where compiled kernels are cached: one folder per version of the kernel sources.

    numba invalidates a cached function only when its own file changes, not when a
    kernel it inlines from another file does; after an upgrade or an edit that could
    load stale machine code. Keying the folder by a hash of every kernel source
    (:func:`kernel_sources`) and of the numba and numpy versions makes any such change
    start a clean cache. ``HAIRSIM_CACHE_DIR`` (or else ``NUMBA_CACHE_DIR``, or else
    ``$XDG_CACHE_HOME/hairsim``) chooses the base folder.
    """
    package = Path(__file__).resolve().parent
    digest = hashlib.sha256(f"numba {numba.__version__} numpy {np.__version__}".encode())
    for source in kernel_sources(package):
        digest.update(source.relative_to(package).as_posix().encode())
        digest.update(source.read_bytes())
    base = (os.environ.get("HAIRSIM_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
            or os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "hairsim"))
    return os.path.join(base, f"kernels-{digest.hexdigest()[:16]}")


# Must be set before the first @njit(cache=True) decorator runs; every kernel module
# imports this one first.
numba.config.CACHE_DIR = _cache_dir()

# numba starts its threading layer when it *compiles* a parallel kernel, not when it
# loads one from the cache. A cached serial kernel (a frame loop) that calls parallel
# ones, loaded in a fresh process, then jumps into a runtime that was never started and
# segfaults (numba 0.68; compare numba#4807). Starting the layer here, through the
# public API, makes every process safe.
numba.get_num_threads()

_FLAGS = dict(cache=True, error_model="numpy", fastmath=False, nogil=True)

#: The same flags for the implementations behind ``numba.extending.overload`` (the
#: generic verbs of forces and integrators).
OVERLOAD_OPTIONS = dict(_FLAGS)


def njit(*args, **kwargs):
    """Serial kernel: ``numba.njit`` with the project's flags."""
    return numba.njit(*args, **{**_FLAGS, **kwargs})


def pnjit(*args, **kwargs):
    """Parallel kernel (``prange`` loops): only for owner-writes loops, measured to pay."""
    return numba.njit(*args, **{**_FLAGS, "parallel": True, **kwargs})


prange = numba.prange
literal_unroll = numba.literal_unroll


class Dispatch:
    """A table from packed NamedTuple types to njit implementations: the body of a
    generic verb (``forces.protocol``, ``integrators.protocol``). A verb's overload looks
    up the packed type of its first argument here when it is compiled, so a new force or
    integrator registers its kernels from its own module and nothing else changes."""

    def __init__(self, name: str):
        self.name = name
        self.impls = {}

    def register(self, cls, fn) -> None:
        self.impls[cls] = fn

    def find(self, numba_type):
        """The implementation for a numba type (a NamedTuple's), or None."""
        return self.impls.get(getattr(numba_type, "instance_class", None))

    def knows(self, numba_type) -> bool:
        return getattr(numba_type, "instance_class", None) in self.impls

#: Below this many springs the serial scatter beats the parallel two-pass kernels
#: (thread wake-up dominates); measured crossover in bench/RESULTS.md.
#: The choice between kernels depends on problem size only, never on the thread
#: count, so the arithmetic (and every output bit) is the same at any thread count.
PARALLEL_MIN_ITEMS = 2_000
