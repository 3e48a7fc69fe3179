"""The kernel cache key covers exactly the code that numba compiles."""

from pathlib import Path

import hairsim
from hairsim._jit import kernel_sources

PACKAGE = Path(hairsim.__file__).resolve().parent


def _names(files):
    return {f.relative_to(PACKAGE).as_posix() for f in files}


def test_every_kernel_module_and_its_imports_are_hashed():
    keyed = _names(kernel_sources(PACKAGE))
    defining = {f.relative_to(PACKAGE).as_posix() for f in PACKAGE.rglob("*.py")
                if "_jit import" in f.read_text()}
    assert defining <= keyed
    # modules kernels read from without defining kernels themselves
    assert {"state.py", "timeline.py", "integrators/__init__.py", "collide.py", "keyframes.py"} <= keyed


def test_driver_code_does_not_invalidate_the_cache():
    keyed = _names(kernel_sources(PACKAGE))
    for driver in ("cli.py", "runner.py", "output.py", "scene/schema.py", "render/__init__.py", "sweep.py"):
        assert driver not in keyed
