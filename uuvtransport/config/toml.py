"""The resolved scenario out as TOML (through tomli-w), which `parse_scenario` reads back equal."""

from __future__ import annotations

import dataclasses
from typing import Any

import tomli_w

from uuvtransport.config.tables.scenario import (
    Scenario,
)


def _shown(v: Any) -> str:
    """A default as the reference page shows it, in TOML's inline syntax (on one line, unlike
    tomli-w's arrays): the page is Markdown, not a TOML file."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    return repr(v)


def _toml_table(obj: Any) -> dict[str, Any]:
    """A config dataclass's fields as a TOML table, unset (None) ones left out, nested tables (a
    dataclass field, e.g. [sensors.imu]) as sub-tables."""
    out: dict[str, Any] = {}
    for g in dataclasses.fields(obj):
        x = getattr(obj, g.name)
        if x is not None:
            out[g.name] = _toml_table(x) if dataclasses.is_dataclass(x) else x
    return out


def scenario_to_toml(sc: Scenario) -> str:
    """The resolved scenario (defaults filled in) as TOML, which `parse_scenario` reads back equal.

    Written by tomli-w: top-level keys, then a table per section, then the [[obstacles]] and
    [[events]] arrays.
    """
    top: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    arrays: dict[str, Any] = {}
    for f in dataclasses.fields(sc):
        if f.metadata.get("internal"):
            continue
        v = getattr(sc, f.name)
        if dataclasses.is_dataclass(v):
            tables[f.name] = _toml_table(v)
        elif isinstance(v, tuple) and f.name in ("obstacles", "events"):
            if v:
                arrays[f.name] = [_toml_table(item) for item in v]
        else:
            top[f.name] = v
    return tomli_w.dumps({**top, **tables, **arrays})
