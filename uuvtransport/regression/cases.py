"""The regression cases: the shipped folder, its case names and each case's bounds file.

Each case is a scenario file in `scenarios/regression/` (`CASE.toml`) with its bounds beside it
(`CASE.bounds.toml`, written by `bounds.write_bounds`).
"""

from __future__ import annotations

import sysconfig
import tomllib
from pathlib import Path
from typing import Any

from uuvtransport.config.schema import Scenario, ScenarioError, load_scenario
from uuvtransport.paths import resource_path

__all__ = [
    "DEFAULT_SETTLE_S",
    "FAST_MAX_DURATION_S",
    "bounds_path",
    "case_settings",
    "cases_dir",
    "installed",
    "is_fast",
    "list_cases",
    "load_bounds",
]

DEFAULT_SETTLE_S = 15.0  # s: after-settling figures start here unless the bounds file says otherwise
FAST_MAX_DURATION_S = 25.0  # s simulated: a new case this short is marked fast
EPS = 1e-9


def cases_dir() -> Path:
    """The folder of the shipped regression cases (`scenarios/regression/`)."""
    return resource_path("scenarios", "regression")


def list_cases(directory: Path | None = None) -> list[str]:
    """The case names (scenario stems) in the folder, sorted."""
    d = directory or cases_dir()
    return sorted(p.name[: -len(".toml")] for p in d.glob("*.toml") if not p.name.endswith(".bounds.toml"))


def bounds_path(directory: Path, case: str) -> Path:
    return directory / f"{case}.bounds.toml"


def load_bounds(directory: Path, case: str) -> dict[str, Any] | None:
    p = bounds_path(directory, case)
    if not p.exists():
        return None
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(p, "", f"expected valid TOML ({exc})") from None


def case_settings(directory: Path, case: str) -> tuple[Scenario, dict[str, Any] | None]:
    sc = load_scenario(directory / f"{case}.toml")
    return sc, load_bounds(directory, case)


def installed(directory: Path) -> bool:
    """Whether the folder lies in an installed package (site-packages), not a source checkout."""
    d = directory.resolve()
    roots = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib")}
    return any(r == d or r in d.parents for r in roots) or any(
        part in ("site-packages", "dist-packages") for part in d.parts
    )


def is_fast(sc: Scenario, bounds: dict[str, Any] | None) -> bool:
    if bounds is not None and "fast" in bounds:
        return bool(bounds["fast"])
    return sc.duration_s <= FAST_MAX_DURATION_S + EPS
