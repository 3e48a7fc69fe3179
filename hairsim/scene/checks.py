"""Value checks of the scene schema: each takes a value of the right Python type and
returns None when it is acceptable, else a short text saying what was expected (the
caller names the file, table and key).

Booleans are not numbers here (``bool`` is an ``int`` subclass in Python, and TOML's
``true`` must not become an index or a coordinate), and every number must be finite.
"""

from __future__ import annotations

import math
import re
import reprlib

from .colours import NAMES
from .limits import MAX_FPS, MAX_FRAMES, MAX_PIXELS, MIN_DT, MIN_FPS

NUMBER = (int, float)
INT64 = (-(2**63), 2**63 - 1)

_repr = reprlib.Repr()
_repr.maxlevel, _repr.maxlist, _repr.maxtuple, _repr.maxdict = 3, 6, 6, 4
_repr.maxstring, _repr.maxother, _repr.maxlong = 40, 40, 40


def show(value) -> str:
    """A short repr of a scene value for a one-line message (long and deeply nested
    arrays are elided with ``...``)."""
    return _repr.repr(value)


def is_number(c) -> bool:
    return isinstance(c, NUMBER) and not isinstance(c, bool)


def finite(c) -> bool:
    return is_number(c) and math.isfinite(c)


def is_index(i) -> bool:
    """An integer >= 0 that fits in 64 bits (not a bool, not 0.5)."""
    return isinstance(i, int) and not isinstance(i, bool) and 0 <= i <= INT64[1]


def _first_bad(items, ok) -> str:
    k = next(k for k, item in enumerate(items) if not ok(item))
    return f" (item {k} is {show(items[k])})"


def positive(v):
    return None if v > 0 else "must be > 0"


def non_negative(v):
    return None if v >= 0 else "must be >= 0"


def fraction(v):
    return None if 0 < v < 1 else "must be in (0, 1)"


def halving_levels(v):
    return None if 0 <= v <= 10 else "must be between 0 and 10"


def unit_interval(v):
    return None if 0 <= v <= 1 else "must be in [0, 1]"


def at_least_2(v):
    return None if v >= 2 else "must be >= 2"


def vec3(v):
    if not (isinstance(v, list) and len(v) == 3 and all(finite(c) for c in v)):
        return "must be a list of 3 finite numbers [x, y, z]"
    return None


def nonzero_vec3(v):
    return vec3(v) or (None if any(c != 0 for c in v) else "must not be the zero vector")


def positive_vec3(v):
    return vec3(v) or (None if all(c > 0 for c in v) else "must have 3 numbers > 0")


def vec3_list(v):
    text = "must be a non-empty list of [x, y, z] (3 finite numbers each)"
    if not (isinstance(v, list) and v):
        return text
    if not all(vec3(p) is None for p in v):
        return text + _first_bad(v, lambda p: vec3(p) is None)
    return None


def number_list(v):
    text = "must be a non-empty list of finite numbers"
    if not (isinstance(v, list) and v):
        return text
    if not all(finite(c) for c in v):
        return text + _first_bad(v, finite)
    return None


def increasing_times(v):
    if number_list(v) or any(b <= a for a, b in zip(v, v[1:])):
        return "must be a non-empty list of strictly increasing finite times"
    return None


def index_pairs(v):
    text = "must be a list of [i, j] pairs of integers >= 0"
    pair = lambda p: isinstance(p, list) and len(p) == 2 and all(is_index(i) for i in p)
    if not isinstance(v, list):
        return text
    if not all(pair(p) for p in v):
        return text + _first_bad(v, pair)
    return None


def box(v):
    if not (isinstance(v, list) and len(v) == 2 and all(vec3(p) is None for p in v)):
        return "must be [[x0, y0, z0], [x1, y1, z1]]"
    return None


def masses(v):
    """A total mass [kg] > 0, or a non-empty list of particle masses > 0."""
    if isinstance(v, list):
        good = lambda m: finite(m) and m > 0
        if not v:
            return "must be a number > 0 or a non-empty list of numbers > 0"
        return None if all(good(m) for m in v) else "must be a list of finite numbers > 0" + _first_bad(v, good)
    return None if v > 0 else "must be > 0"


def time_step(v):
    if v <= 0:
        return "must be > 0"
    return None if v >= MIN_DT else f"must be >= {MIN_DT:g} s (smaller substeps cannot be counted or run)"


def frame_rate(v):
    return None if MIN_FPS <= v <= MAX_FPS else f"must be between {MIN_FPS:g} and {MAX_FPS:g} frames per second"


def frame_count(v):
    return None if 1 <= v <= MAX_FRAMES else f"must be between 1 and {MAX_FRAMES:,}"


def pixels(v):
    return None if 1 <= v <= MAX_PIXELS else f"must be between 1 and {MAX_PIXELS} px"


_HEX = re.compile(r"#?(0x)?([0-9a-f]{6}|[0-9a-f]{8})")
def colour(v):
    """A colour the renderer accepts: #rrggbb, #rrggbbaa, or a colour name of pyvista's
    (CSS, ParaView, Tableau and VTK names, ``scene/colours.py``; case, spaces, '-' and '_'
    ignored). Stricter than pyvista on hex: it reads '#12345' as #123405, this refuses it."""
    name = v.lower().translate(str.maketrans("", "", "_- "))
    if _HEX.fullmatch(name) or name in NAMES:
        return None
    return "must be a colour name (e.g. white, light_gray) or a hex colour #rrggbb or #rrggbbaa"
