"""A case's bounds: the margins, the bounds file made from a run's figures, and the comparison.

A bound is a real run's measured figure plus a stated margin (`MARGINS`; two-sided figures also
`LOWER_MARGINS`); the bounds file is TOML written through tomli-w.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from uuvtransport.config.schema import Scenario
from uuvtransport.io import safe
from uuvtransport.regression.cases import DEFAULT_SETTLE_S, EPS, FAST_MAX_DURATION_S

__all__ = [
    "GOAL_PROGRESS_MARGIN",
    "LOWER_MARGINS",
    "MARGINS",
    "Row",
    "bound_of",
    "compare",
    "make_bounds",
    "write_bounds",
]

# metric -> (scale, absolute slack, unit): bound = measured × scale + slack
MARGINS: dict[str, tuple[float, float, str]] = {
    "peak_tension_n": (1.25, 5.0, "N"),
    "snatch_peak_n": (1.25, 5.0, "N"),
    "sustained_tension_after_settle_n": (1.03, 0.0, "N"),  # two-sided: see LOWER_MARGINS
    "slack_intervals": (1.5, 3.0, ""),  # a count that chatters as a cable snaps taut: wider
    "slack_time_s": (1.25, 0.5, "s"),
    "time_above_threshold_s": (1.25, 0.5, "s"),
    "max_edge_error_after_settle_m": (1.25, 0.02, "m"),
    "rms_edge_error_after_settle_m": (1.25, 0.01, "m"),
    "recovery_time_s": (1.25, 1.0, "s"),
    # cases with sensing on (summary.json's `sensing`): the navigation error against the truth
    "nav_position_rms_m": (1.25, 0.05, "m"),
    "nav_position_max_m": (1.25, 0.1, "m"),
    "nav_heading_rms_deg": (1.25, 0.2, "deg"),
    "thruster_energy_wh": (1.1, 0.1, "W·h"),  # two-sided: see LOWER_MARGINS
}
GOAL_PROGRESS_MARGIN = (0.2, 0.5)  # the final goal distance may grow by 20 % of the progress + 0.5 m
# metric -> scale: the figures held from below too, lower bound = measured × scale (a move either way
# is a change to review: the sustained tension within ±3 %, the peaks above 0.8 × measured)
LOWER_MARGINS: dict[str, float] = {
    "sustained_tension_after_settle_n": 0.97,
    "peak_tension_n": 0.8,
    "snatch_peak_n": 0.8,
    "thruster_energy_wh": 0.9,
}


def bound_of(metric: str, measured: float | None, start_goal: float) -> tuple[float | None, str]:
    """(bound, margin in words) for a measured figure."""
    if metric == "final_goal_distance_m":
        a, b = GOAL_PROGRESS_MARGIN
        assert measured is not None
        progress = max(0.0, start_goal - measured)
        return math.ceil(
            (measured + a * progress + b) * 1e4
        ) / 1e4, f"measured + {a:g} × progress ({progress:.2f} m) + {b:g} m"
    base = metric.split(".")[0]
    scale, slack, unit = MARGINS[base]
    words = f"measured × {scale:g} + {slack:g}{(' ' + unit) if unit else ''}"
    if measured is None:
        return None, "not recovered when the bounds were made: not required"
    bound = measured * scale + slack
    if base == "slack_intervals":
        return int(math.floor(bound)), words + ", rounded down"
    return math.ceil(bound * 1e4) / 1e4, words


def make_bounds(
    case: str, sc: Scenario, measured: dict[str, Any], old: dict[str, Any] | None
) -> dict[str, Any]:
    """The bounds file's content for a case from its measured figures (keeping old settings and outcomes)."""
    import mujoco

    from uuvtransport import __version__

    old = old or {}
    expect = dict(old.get("expect", {}))
    expect.setdefault("status", measured["status"])
    expect.setdefault("cable_breaks", measured["cable_breaks"])
    metrics: dict[str, dict[str, Any]] = {}
    for k, v in measured.items():
        if k in ("status", "cable_breaks", "start_goal_distance_m") or k.startswith("_"):
            continue
        bound, words = bound_of(k, v, measured["start_goal_distance_m"])
        metrics[k] = {
            "measured": "none" if v is None else round_figure(v),
            "margin": words,
            "bound": "none" if bound is None else bound,
        }
        if k in LOWER_MARGINS and v is not None:
            metrics[k]["lower_margin"] = f"measured × {LOWER_MARGINS[k]:g}"
            metrics[k]["lower"] = math.floor(float(v) * LOWER_MARGINS[k] * 1e4) / 1e4
    return {
        "case": case,
        "fast": bool(old.get("fast", sc.duration_s <= FAST_MAX_DURATION_S + EPS)),
        "settle_s": float(old.get("settle_s", DEFAULT_SETTLE_S)),
        "generated": datetime.date.today().isoformat(),
        "generated_by": "python -m uuvtransport.regression.suite --update-bounds",
        "package_version": __version__,
        "mujoco_version": mujoco.__version__,
        "seed": sc.seed,
        "duration_s": sc.duration_s,
        "controller": sc.controller.kind,
        "expect": expect,
        "metrics": metrics,
    }


def round_figure(v: Any) -> Any:
    return round(float(v), 6) if isinstance(v, float) else v


@dataclass
class Row:
    """One compared figure."""

    case: str
    metric: str
    measured: Any
    bound: Any
    passed: bool
    margin: str = ""
    lower: Any = None  # the lower bound of a two-sided figure (`LOWER_MARGINS`), else None

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def compare(case: str, measured: dict[str, Any], bounds: dict[str, Any]) -> list[Row]:
    """Measured figures against a bounds file's content: one row per figure (and per missing one)."""
    rows = []
    expect = bounds.get("expect", {})
    for k in ("status", "cable_breaks"):
        if k in expect:
            rows.append(Row(case, k, measured[k], expect[k], measured[k] == expect[k], "exact"))
    metrics = bounds.get("metrics", {})
    for k, v in measured.items():
        if k in ("status", "cable_breaks", "start_goal_distance_m") or k.startswith("_"):
            continue
        b = metrics.get(k)
        if b is None:
            rows.append(Row(case, k, v, "missing", False, "no bound: run --update-bounds"))
            continue
        bound, lower = b.get("bound"), b.get("lower")
        if bound == "none":
            ok = True  # not required (it was not reached when the bounds were made)
        elif v is None:
            ok = False  # it was reached then and is not now
        else:
            ok = float(v) <= float(bound) + EPS and (lower is None or float(v) >= float(lower) - EPS)
        margin = b.get("margin", "") + (f"; from below {b['lower_margin']}" if "lower_margin" in b else "")
        rows.append(Row(case, k, v, bound, ok, margin, lower))
    for k in metrics:
        if k not in measured:
            rows.append(
                Row(case, k, "missing", metrics[k].get("bound"), False, "bound for a figure not measured")
            )
    return rows


_HEADER = (
    "# Bounds for the regression case {case} ({case}.toml beside this file), made from a real run:",
    "# each figure's `measured` is that run's value and `bound` = measured plus the stated `margin`.",
    "# Regenerate after a controller, gain or model change (keeps fast, settle_s and [expect]):",
    "#   python -m uuvtransport.regression.suite --update-bounds {case}",
    "# fast: whether the default test suite runs it; settle_s: after-settling figures count from here.",
    "# [expect]: the stated outcome, compared exactly; edit by hand if a new outcome is intended.",
)


def write_bounds(path: Path, case: str, b: dict[str, Any]) -> None:
    """Write a case's bounds `b` (`make_bounds`) to `path` as TOML, under a header that says how it
    was made; whole or not at all, never through a link planted at its name (`io.safe`).

    Raises:
        ValueError: for a figure that is not finite (TOML would store it, a bound must not be).
    """
    for name, t in b["metrics"].items():
        for k, v in t.items():
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"cannot store {v} in a bounds file ({name}.{k})")
    text = "\n".join(line.format(case=case) for line in _HEADER) + "\n" + tomli_w.dumps(b)
    assert tomllib.loads(text) == b, "bounds file round trip"
    safe.write_text(path, text)
