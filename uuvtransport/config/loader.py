"""Scenario files in: `load_scenario` (a path or a shipped name, with dotted overrides),
`parse_scenario` (a parsed TOML table), `apply_overrides`, `override`, `check_value`."""

from __future__ import annotations

import dataclasses
import os
import re
import stat
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uuvtransport.config.coerce import _bad_char, _build, _check_range, _convert, _plain, _short
from uuvtransport.config.fields import MAX_FILE_BYTES, ScenarioError
from uuvtransport.config.tables.scenario import (
    Scenario,
    _validate,
)
from uuvtransport.config.toml import scenario_to_toml


def parse_scenario(data: dict[str, Any], file: str | Path = "<scenario>") -> Scenario:
    """Validate a parsed TOML table into a `Scenario`.

    Raises:
        ScenarioError: naming the file, the key and what was expected.
    """
    try:
        sc = _build(Scenario, data, str(file), "")
    except RecursionError:  # a table nested thousands deep, handed over already parsed
        raise ScenarioError(file, "", "expected a scenario table, got one nested too deeply") from None
    if not sc.name:
        sc = dataclasses.replace(sc, name=Path(str(file)).stem)
    return dataclasses.replace(_validate(sc, str(file)), source=str(file))


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file (a path, or a shipped scenario's name such as 'single_lift').

    The file must be a regular file of at most `MAX_FILE_BYTES` (a device such as /dev/zero or a
    FIFO would be read until memory runs out, or block).

    Args:
        path: a file path or a shipped scenario's name.
        overrides: dotted keys and their values, applied to the file's tables before validation
            and validated exactly like the file (`{"controller.k_a": 14.0, "duration_s": 60.0,
            "obstacles[0].center_m": [1, 2, 3]}`).

    Raises:
        ScenarioError: for a missing or unreadable file, bad TOML, or any invalid field or override.
        TypeError: `overrides` is not a mapping (dict, or any `collections.abc.Mapping`).
    """
    from uuvtransport.paths import scenario_path

    if overrides is not None:
        _check_overrides(overrides)  # before the file is read: a list of pairs is not a mapping
    try:
        p = scenario_path(path)
        st = os.stat(p)  # stat, not open: opening a FIFO would block
    except FileNotFoundError:
        from uuvtransport.paths import shipped_scenarios

        shipped = ", ".join(shipped_scenarios())
        raise ScenarioError(
            path, "", f"no such scenario file (expected a path or a shipped scenario: {shipped})"
        ) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        why = exc.__class__.__name__
        raise ScenarioError(_short(str(path), 80), "", f"cannot read the file ({why})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(p, "", "expected a regular file (not a folder, device or pipe)")
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(p, "", f"expected a file of at most {MAX_FILE_BYTES} bytes, got {st.st_size}")
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)  # bounded even if the file grows after the stat
        if len(raw) > MAX_FILE_BYTES:
            raise ScenarioError(p, "", f"expected a file of at most {MAX_FILE_BYTES} bytes")
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(
            path, "", f"cannot read the file as UTF-8 text ({exc.__class__.__name__})"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        dup = _duplicate_key(text, str(exc))
        if dup is not None:
            raise ScenarioError(p, dup, "expected each key once, got it a second time") from None
        raise ScenarioError(p, "", f"expected valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(p, "", "expected TOML nested at most a few hundred levels deep") from None
    except ValueError as exc:  # tomllib passes int()'s own: an integer of more than 4300 digits
        raise ScenarioError(p, "", f"expected valid TOML ({_short(str(exc), 80)})") from None
    if overrides:
        apply_overrides(data, overrides, p)
    return parse_scenario(data, p)


def _duplicate_key(text: str, message: str) -> str | None:
    """The dotted key that tomllib refused as given twice ("Cannot overwrite a value", "Cannot
    declare ... twice"), found in the text; None for any other TOML error."""
    if "Cannot overwrite" not in message and "Cannot declare" not in message:
        return None
    seen: set[str] = set()
    table = ""
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()  # a '#' inside a quoted key or string is rare; tolerated
        if not line:
            continue
        if line.startswith("[["):
            table = line.strip("[] ")
            seen = {k for k in seen if not k.startswith(table + ".")}  # a new element of the array
            continue
        if line.startswith("["):
            table = line.strip("[] ")
            if table in seen:
                return table
            seen.add(table)
            continue
        if "=" in line:
            k = ".".join(part.strip().strip("\"'") for part in line.split("=", 1)[0].split("."))
            full = f"{table}.{k}" if table else k
            if full in seen:
                return full if len(full) <= 60 and _bad_char(full) is None else _short(full, 60)
            seen.add(full)
    return None


def check_value(cls: type, name: str, value: Any, source: str, key: str = "") -> Any:
    """`value` for field `name` of the dataclass `cls`, converted and checked against the field's
    type and documented range as a scenario file's value would be (for command-line overrides).

    Args:
        source: what to name as the file in the error (e.g. "--duration").
        key: the key to name (default: none, the source says it).

    Raises:
        ScenarioError: for a wrong type or a value out of range.
    """
    f = {g.name: g for g in dataclasses.fields(cls)}[name]
    val = _convert(typing.get_type_hints(cls)[name], value, source, key)
    _check_range(f, val, source, key)
    return val


_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")


def _check_overrides(overrides: Any) -> None:
    if not isinstance(overrides, Mapping):
        raise TypeError(
            "overrides: expected a mapping of dotted keys to values, such as {'controller.k_a': 14.0}; "
            f"got {type(overrides).__name__}"
        )


def apply_overrides(
    data: dict[str, Any], overrides: Mapping[str, Any], file: str | Path = "<overrides>"
) -> None:
    """Set dotted keys (`"controller.k_a"`, `"obstacles[1].size_m"`) in a scenario's raw tables, in place.

    Only the path is checked here (an intermediate that is not a table, an index out of range);
    the values are validated with the whole scenario by `parse_scenario`.

    Raises:
        ScenarioError: naming the key.
        TypeError: `overrides` is not a mapping.
    """
    _check_overrides(overrides)
    for key, value in overrides.items():
        value = _plain(value)
        parts = str(key).split(".")
        if not key or any(not part for part in parts):
            raise ScenarioError(file, str(key), "expected a dotted key such as 'controller.k_a'")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            m = _INDEXED.match(part)
            name, index = (m.group(1), int(m.group(2))) if m else (part, None)
            if not isinstance(node, dict):
                raise ScenarioError(file, key, f"'{'.'.join(parts[:i])}' is not a table")
            if index is None:
                if last:
                    node[name] = list(value) if isinstance(value, tuple) else value
                else:
                    node = node.setdefault(name, {})
                continue
            items = node.get(name)
            if not isinstance(items, list) or not 0 <= index < len(items):
                n = len(items) if isinstance(items, list) else 0
                raise ScenarioError(file, key, f"an index below {n} (the file has {n} [[{name}]] entries)")
            if last:
                items[index] = value
            else:
                node = items[index]


def override(sc: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """The scenario with dotted overrides applied, validated like a file (unlike `dataclasses.replace`).

    Raises:
        ScenarioError: naming the key.
    """
    data = tomllib.loads(scenario_to_toml(sc))
    apply_overrides(data, overrides, sc.source or sc.name)
    out = parse_scenario(data, sc.source or sc.name)
    return dataclasses.replace(out, name=sc.name, source=sc.source)
