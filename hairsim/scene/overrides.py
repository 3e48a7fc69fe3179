"""Scene overrides: set one scene key by its path, as `hairsim run --set` and
`hairsim sweep --param` do.

A path is ``table.key`` for a plain table (``simulation.dt``, ``render.width``) and
``table.which.key`` for an array of tables (``object.hair.bending_stiffness``, ``collider.1.radius``),
where ``which`` is a table's ``name`` (an object without one is named after its kind, as
the scene names it) or its 1-based position. A value is written in TOML (``1e-3``,
``true``, ``"lines"``, ``[0, 0, -9.81]``); a bare word is taken as a string.
"""

from __future__ import annotations

import copy
import tomllib

from ..errors import SceneError
from .schema import RETIRED, TABLES


def parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str, where: str = "--set") -> tuple[str, object]:
    path, eq, value = text.partition("=")
    if not eq or not path.strip():
        raise SceneError(where, f"expected PATH=VALUE (e.g. simulation.dt=1e-4), got {text!r}")
    return path.strip(), parse_value(value.strip())


def _row(rows: list, table: str, which: str, path: str, source: str) -> dict:
    if which.isdigit():
        k = int(which)
        if not 1 <= k <= len(rows):
            raise SceneError(source, f"'{path}': there is no [[{table}]] #{k} (the scene has {len(rows)})")
        return rows[k - 1]
    found = [r for r in rows if isinstance(r, dict) and (r.get("name") or r.get("kind")) == which]
    if not found:
        names = ", ".join(str(r.get("name") or r.get("kind")) for r in rows if isinstance(r, dict)) or "none"
        raise SceneError(source, f"'{path}': no [[{table}]] named '{which}' (have: {names}; or use its number)")
    if len(found) > 1:
        raise SceneError(source, f"'{path}': {len(found)} [[{table}]] tables are named '{which}'; use its number")
    return found[0]


def check_path(path: str, source: str = "--set") -> tuple[str, str | None, str]:
    """(table, which, key) of a path, or SceneError naming what is wrong with it."""
    parts = path.split(".")
    table = parts[0]
    if table not in TABLES:
        raise SceneError(source, f"'{path}': unknown table '{table}' (allowed: {', '.join(TABLES)})")
    keys, is_array = TABLES[table]
    if len(parts) != (3 if is_array else 2):
        form = f"{table}.NAME_OR_NUMBER.KEY" if is_array else f"{table}.KEY"
        raise SceneError(source, f"'{path}': expected {form}")
    key = parts[-1]
    if key in RETIRED.get(table, {}):
        raise SceneError(source, f"'{path}': {RETIRED[table][key]}")
    if key not in keys:
        raise SceneError(source, f"'{path}': unknown key '{key}' in [{table}] (allowed: {', '.join(keys)})")
    return table, (parts[1] if is_array else None), key


def coerce(path: str, value):
    """An integral float for an integer key becomes an int (ranges produce floats)."""
    table, _, key = check_path(path)
    types = TABLES[table][0][key].types
    types = types if isinstance(types, tuple) else (types,)
    if int in types and float not in types and isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def apply(data: dict, overrides, source: str) -> dict:
    """A copy of the raw scene ``data`` with each (path, value) of ``overrides`` set."""
    data = copy.deepcopy(data)
    for path, value in overrides:
        table, which, key = check_path(path, source)
        if which is None:
            target = data.setdefault(table, {})
            if not isinstance(target, dict):
                raise SceneError(source, f"'{path}': [{table}] is not a table")
        else:
            target = _row(data.get(table, []), table, which, path, source)
        target[key] = coerce(path, value)
    return data
