"""The scenario's limits (each measured: the reference page says how), `ScenarioError`, and `_f`:
a table field with its unit, default, range and meaning in its metadata."""

from __future__ import annotations

from dataclasses import field
from pathlib import Path
from typing import Any

Vec3 = tuple[float, float, float]


# Limits on what a scenario may ask for; each was measured, `_LIMIT_DOCS` says how (and the reference
# page repeats it, "Limits").
COORD_LIMIT_M = 1e5  # |x|, |y|, |z| of every position, m


SIZE_MIN_M = 0.01  # smallest obstacle semi-axis, m


SIZE_MAX_M = 1e4  # largest obstacle semi-axis, m (a tenth of the coordinate range)


EXPONENT_MIN = 0.1  # smallest superquadric exponent


EXPONENT_MAX = 10.0  # largest superquadric exponent


SPEED_LIMIT_M_S = 10.0  # each component of obstacle velocities, currents and gusts, m/s


MAX_OBSTACLES = 1000


MAX_FILE_BYTES = 1 << 20  # a scenario file, bytes (the shipped ones are under 4 KiB)


class ScenarioError(ValueError):
    """Bad scenario input: names the file, the key and what was expected."""

    def __init__(self, file: str | Path, key: str, expected: str) -> None:
        self.file, self.key, self.expected = str(file), key, expected
        super().__init__(f"{file}: {key}: {expected}" if key else f"{file}: {expected}")


def _f(
    default: Any,
    unit: str,
    doc: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """A documented field: unit, meaning, and the range the loader enforces."""
    meta = {"unit": unit, "doc": doc, "lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices}
    if isinstance(default, list | dict):
        return field(default_factory=lambda: default, metadata=meta)
    return field(default=default, metadata=meta)
