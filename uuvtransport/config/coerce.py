"""TOML values into the tables' types: the coercer (numbers, strings, arrays, nested tables), each
field's range, and the one-line error naming the file, the key and what was expected."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
import unicodedata
from typing import Any

from uuvtransport.config.fields import MAX_OBSTACLES, ScenarioError, Vec3
from uuvtransport.config.tables.controller import (
    CONTROLLER_KINDS_RENAMED,
)


def _short(value: Any, limit: int = 40) -> str:
    """repr(value) cut to about `limit` characters: a huge bad value must not flood the error line."""
    try:
        r = repr(value)
    except (RecursionError, ValueError):  # a deeply nested array, an integer of > 4300 digits
        return f"a {type(value).__name__}"
    return r if len(r) <= limit else f"{r[: limit - 3]}... ({len(r)} characters)"


def _bad_char(text: str) -> str | None:
    """The first control character (Unicode Cc: newline, tab, NUL, ...) or lone surrogate in text."""
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cs"):
            return ch
    return None


def _typename(tp: Any) -> str:
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if tp == Vec3:
        return "an array of 3 numbers"
    return str(tp)


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as the Python values they hold (np.int64(3) -> 3, an array -> a list),
    so that the API takes them wherever it takes Python's (numpy itself is not imported here)."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value] if any(type(v).__module__ == "numpy" for v in value) else value
    return value


def _number(value: Any, file: str, key: str, integer: bool = False) -> float | int:
    value = _plain(value)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScenarioError(
            file, key, f"expected {'an integer' if integer else 'a number'}, got {_short(value)}"
        )
    if integer and not isinstance(value, int):
        raise ScenarioError(file, key, f"expected an integer, got {_short(value)}")
    if isinstance(value, int) and abs(value) > 2**63:  # no field takes more; float() would overflow
        raise ScenarioError(file, key, f"expected a number of at most 19 digits, got {_short(value)}")
    if not math.isfinite(value):
        raise ScenarioError(file, key, f"expected a finite number, got {_short(value)}")
    return int(value) if integer else float(value)


def _convert(tp: Any, value: Any, file: str, key: str) -> Any:
    value = _plain(value)
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(args[0], value, file, key)
    if tp is float:
        return _number(value, file, key)
    if tp is int:
        return _number(value, file, key, integer=True)
    if tp is str:
        if not isinstance(value, str):
            raise ScenarioError(file, key, f"expected a string, got {_short(value)}")
        bad = _bad_char(value)
        if bad is not None:
            # a newline in a name makes the run's own log unreadable; a NUL ends a MuJoCo name early
            raise ScenarioError(
                file,
                key,
                f"expected a string without control characters, got {ascii(bad)} in {_short(value)}",
            )
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(file, key, f"expected true or false, got {_short(value)}")
        return value
    if origin is tuple:
        items = typing.get_args(tp)
        if not isinstance(value, list | tuple):
            raise ScenarioError(file, key, f"expected an array, got {_short(value)}")
        if len(items) == 2 and items[1] is Ellipsis:
            return tuple(_convert(items[0], v, file, f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(items):
            raise ScenarioError(file, key, f"expected an array of {len(items)} numbers, got {_short(value)}")
        return tuple(
            _convert(a, v, file, f"{key}[{i}]") for i, (a, v) in enumerate(zip(items, value, strict=True))
        )
    if dataclasses.is_dataclass(tp):
        return _build(typing.cast(type, tp), value, file, key)
    raise TypeError(f"unsupported field type {tp!r}")  # a programming error, not bad input


def _check_range(f: dataclasses.Field, value: Any, file: str, key: str) -> None:
    m = f.metadata
    if m.get("choices") and value in CONTROLLER_KINDS_RENAMED and f.name == "kind":
        raise ScenarioError(
            file,
            key,
            f"{value!r} was renamed {CONTROLLER_KINDS_RENAMED[value]!r} (the tuned law without one part)",
        )
    if m.get("choices") and value not in m["choices"]:
        raise ScenarioError(file, key, f"expected one of {', '.join(m['choices'])}; got {_short(value)}")
    if isinstance(value, tuple):  # a vector or a list of them: the range holds for every component
        for i, v in enumerate(value):
            _check_range(f, v, file, f"{key}[{i}]")
        return
    if isinstance(value, int | float) and not isinstance(value, bool):
        lo, hi = m.get("lo"), m.get("hi")
        if lo is not None and (value <= lo if m.get("lo_open") else value < lo):
            raise ScenarioError(
                file, key, f"expected a value {'>' if m.get('lo_open') else '≥'} {lo}, got {_short(value)}"
            )
        if hi is not None and value > hi:
            raise ScenarioError(file, key, f"expected a value ≤ {hi}, got {_short(value)}")


# keys that once existed: a file naming one gets what replaced it
REMOVED_KEYS = {
    "sim.cable_timeconst_s": (
        "no longer a key: the cables' stiffness is physical (a solver time constant set it before); "
        "give cable.axial_stiffness_n (EA, N) and cable.axial_damping_ns (C, N·s)"
    ),
}


def _build(cls: type, table: Any, file: str, prefix: str) -> Any:
    if not isinstance(table, dict):
        raise ScenarioError(file, prefix, f"expected a table, got {_short(table)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    kwargs: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if k not in fields:
            if key in REMOVED_KEYS:
                raise ScenarioError(file, key, REMOVED_KEYS[key])
            shown = key if len(key) <= 60 and _bad_char(key) is None else _short(key, 60)
            raise ScenarioError(file, shown, f"unknown key (expected one of: {', '.join(fields)})")
        f = fields[k]
        tp = hints[k]
        if typing.get_origin(tp) is tuple and dataclasses.is_dataclass(typing.get_args(tp)[0]):
            item = typing.get_args(tp)[0]
            if not isinstance(v, list):
                raise ScenarioError(file, key, f"expected an array of tables ([[{k}]]), got {_short(v)}")
            if k == "obstacles" and len(v) > MAX_OBSTACLES:
                raise ScenarioError(
                    file, key, f"expected at most {MAX_OBSTACLES} obstacles (MuJoCo's memory), got {len(v)}"
                )
            kwargs[k] = tuple(_build(item, t, file, f"{key}[{i}]") for i, t in enumerate(v))
            continue
        val = _convert(tp, v, file, key)
        _check_range(f, val, file, key)
        kwargs[k] = val
    return cls(**kwargs)
