"""The validation table's rows and their reports: `Case`, `row`, JSON and Markdown.

Shared by every family of cases (`validation.cases`, `validation.cable_cases`,
`validation.crosscheck`) and by the command (`validation.command`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass

__all__ = ["AXES", "Case", "row", "to_json", "to_markdown"]

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Case:
    """One row of the table: a simulated quantity against its expected value."""

    case: str
    quantity: str
    simulated: float
    expected: float
    rel_error: float  # |sim − exp| / |exp|; absolute where exp is 0
    band: float
    timestep_s: float
    passed: bool


def row(case: str, quantity: str, sim: float, exp: float, band: float, dt: float, miss: bool = False) -> Case:
    err = abs(sim - exp) / abs(exp) if exp != 0.0 else abs(sim - exp)
    ok = err > band if miss else err <= band
    return Case(case, quantity, float(sim), float(exp), float(err), band, dt, bool(ok))


def to_json(rows: Sequence[Case], terms: dict[str, list[float]]) -> str:
    """The JSON report: {"cases": [...], "added_mass": {"hull": [6], "payload": [6]}}."""
    return json.dumps({"cases": [asdict(r) for r in rows], "added_mass": terms}, indent=1)


def to_markdown(rows: Sequence[Case]) -> str:
    """The table in Markdown."""
    out = [
        "| case | quantity | dt, s | simulated | expected | rel. error | band | passed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        dt = f"{r.timestep_s:.6g}" if r.timestep_s else "-"
        out.append(
            f"| {r.case} | {r.quantity} | {dt} | {r.simulated:.6g} | {r.expected:.6g} | "
            f"{r.rel_error:.2e} | {r.band:g} | {'yes' if r.passed else 'NO'} |"
        )
    return "\n".join(out) + "\n"
