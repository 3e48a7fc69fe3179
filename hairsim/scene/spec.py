"""TOML (or a dict) -> a validated spec: every table and nested table checked against
``schema``, defaults filled in.

Every error is a SceneError with a one-line message naming the file, the table and the
key, and saying what was expected.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from pathlib import Path

from ..errors import SceneError
from ..output import toml_bytes
from . import overrides as ov
from .checks import INT64, show
from .limits import MAX_SCENE_BYTES
from .schema import EVENT_NEEDS, NUMBER, REQUIRED, RETIRED, TABLES


def _type_name(types):
    types = types if isinstance(types, tuple) else (types,)
    if float in types:  # an int is a number too
        types = tuple(t for t in types if t is not int)
    names = {int: "an integer", float: "a number", str: "a string", bool: "true or false", list: "an array",
             dict: "a table"}
    return " or ".join(dict.fromkeys(names[t] for t in types))


def check_value(where, name, key, value):
    """The value of one key, checked (type, choices, range); a nested table is validated
    against its own keys and returned with its defaults filled in."""
    types = key.types if isinstance(key.types, tuple) else (key.types,)
    ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
    if isinstance(value, int) and not isinstance(value, bool) and float in types:
        ok = True
    if not ok:
        raise SceneError(where, f"key '{name}' must be {_type_name(key.types)}, got {show(value)}")
    if key.choices and value not in key.choices:
        raise SceneError(where, f"key '{name}' must be one of {', '.join(map(repr, key.choices))}, got {show(value)}")
    if isinstance(value, NUMBER) and not isinstance(value, bool) and not math.isfinite(value):
        raise SceneError(where, f"key '{name}' must be finite, got {value!r}")
    if isinstance(value, int) and not isinstance(value, bool) and not INT64[0] <= value <= INT64[1]:
        raise SceneError(where, f"key '{name}' must fit in 64 bits, got {show(value)}")
    if key.table is not None and isinstance(value, dict):
        keys = key.table(value) if callable(key.table) else key.table
        return validate_table(f"{where} {name}", keys, value)
    if key.check is not None:
        problem = key.check(value)
        if problem:
            raise SceneError(where, f"key '{name}' {problem}, got {show(value)}")
    return value


def validate_table(where, keys, table, retired=None) -> dict:
    if not isinstance(table, dict):
        raise SceneError(where, f"must be a table, got {show(table)}")
    for k in table:
        if retired and k in retired:
            raise SceneError(where, retired[k])
    unknown = [k for k in table if k not in keys]
    if unknown:
        raise SceneError(where, f"unknown key '{unknown[0]}' (allowed: {', '.join(keys)})")
    out = {}
    for name, key in keys.items():
        if name in table:
            out[name] = check_value(where, name, key, table[name])
        elif key.default is REQUIRED:
            raise SceneError(where, f"missing required key '{name}'")
        else:
            out[name] = key.default
    return out


def validate_scene(data: dict, path: str, allow_empty: bool = False) -> dict:
    """The spec of a parsed scene ``data``; ``path`` names it in messages."""
    unknown = [k for k in data if k not in TABLES]
    if unknown:
        raise SceneError(path, f"unknown table '{unknown[0]}' (allowed: {', '.join(TABLES)})")
    spec = {}
    for table, (keys, is_array) in TABLES.items():
        if is_array:
            rows = data.get(table, [])
            if not isinstance(rows, list):
                raise SceneError(f"{path}: [[{table}]]", "must be an array of tables ([[...]])")
            spec[table] = [validate_table(f"{path}: [[{table}]] #{i + 1}", keys, row, RETIRED.get(table))
                           for i, row in enumerate(rows)]
        else:
            spec[table] = validate_table(f"{path}: [{table}]", keys, data.get(table, {}))
    sim = spec["simulation"]
    if sim["duration"] is not None and sim["frames"] is not None:
        raise SceneError(f"{path}: [simulation]", "give 'duration' or 'frames', not both")
    for k, ev in enumerate(spec["event"]):
        for key in EVENT_NEEDS[ev["action"]]:
            if ev[key] is None:
                raise SceneError(f"{path}: [[event]] #{k + 1}", f"action '{ev['action']}' needs key '{key}'")
    if not spec["object"] and not spec["event"] and not allow_empty:
        raise SceneError(path, "the scene has no [[object]] (and no create events)")
    return spec


def _read_bytes(path: Path) -> bytes:
    """The bytes of a scene file: a regular file (a FIFO, device or folder is refused
    before it is opened, so nothing blocks) of at most MAX_SCENE_BYTES."""
    name = str(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise SceneError(name, "no such scene file") from None
    except OSError as exc:
        raise SceneError(name, f"cannot be read ({exc.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise SceneError(name, "is a folder, not a scene file")
    if not stat.S_ISREG(info.st_mode):
        raise SceneError(name, "is not a regular file (a pipe, socket or device); give a .toml scene file")
    if info.st_size > MAX_SCENE_BYTES:
        raise SceneError(name, f"is {info.st_size / 2**20:.0f} MiB; a scene file is at most "
                               f"{MAX_SCENE_BYTES // 2**20} MiB (put large point sets in a mesh file)")
    try:
        with open(path, "rb") as fh:
            return fh.read(MAX_SCENE_BYTES + 1)
    except OSError as exc:
        raise SceneError(name, f"cannot be read ({exc.strerror})") from None


def _parse(raw: bytes, name: str) -> dict:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SceneError(name, f"is not a UTF-8 text file (byte {exc.start} is {raw[exc.start]:#04x})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(name, f"is not valid TOML ({exc})") from None


def read_scene(source, overrides=(), allow_empty: bool = False):
    """(spec, raw bytes, name, base folder) of a scene file path or a scene dict. With
    ``overrides`` (a list of (path, value) as in ``scene.overrides``) the keys are set and
    appended to the raw bytes as comments, so the hash of a run changes with them."""
    name = "<scene>" if isinstance(source, dict) else str(source)
    try:
        if isinstance(source, dict):
            data, base = source, Path.cwd()
            raw = toml_bytes(source)
        else:
            path = Path(source)
            base = path.parent
            raw = _read_bytes(path)
            data = _parse(raw, name)
        if overrides:
            data = ov.apply(data, overrides, name)
            raw += "".join(f"\n# --set {p} = {v!r}" for p, v in overrides).encode()
        return validate_scene(data, name, allow_empty), raw, name, base
    except RecursionError:
        raise SceneError(name, "arrays or tables are nested too deeply (a scene needs at most [[x, y, z], ...])") \
            from None
