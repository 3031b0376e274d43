"""The docs' generated figures reproduce on this install: a moved pin, a changed coefficient or a changed
case fails here instead of leaving the published table silently stale.

Each check re-makes a documented figure the way its script does and compares it with the page to the
printed digits: the hydrodynamic coefficients block of docs/model.md (scripts/hydro_table.py), its
sensor statistics (scripts/sensing_table.py) and the
shipped-timestep rows of docs/validation.md (scripts/validation_doc.py) of every family cheap enough
for the default suite.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from uuvtransport.config.schema import load_scenario
from uuvtransport.validation import cases as validate
from uuvtransport.validation.table import to_markdown

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "scripts"))


def _block(doc: str, marker: str) -> str:
    text = (REPO / "docs" / doc).read_text()
    m = re.search(rf"<!-- {marker}:start -->\n(.*?)\n<!-- {marker}:end -->", text, flags=re.S)
    assert m, f"docs/{doc} has no {marker} block"
    return m.group(1)


def test_the_sensor_statistics_of_model_md_reproduce():
    import sensing_table

    assert _block("model.md", "sensing-stats") == sensing_table.table()


def test_the_hydrodynamics_table_of_model_md_reproduces():
    import hydro_table

    assert _block("model.md", "hydro") == hydro_table.table()


@pytest.mark.parametrize(
    "family",
    [
        "coefficient_method",
        "displacement",
        "righting_moment",
        "static_equilibrium",
        "drag_axial",
        "drag_crossflow",
        "yaw_damping",
        "kirchhoff_coast",
        "snatch_peak",
        "pendulum",
    ],
)
def test_the_validation_table_reproduces_at_the_shipped_step(family):
    sc = load_scenario("single_lift")
    dt = sc.sim.timestep_s
    make = {
        "coefficient_method": lambda: validate._coefficient_method(),
        "displacement": lambda: validate._displacement(sc, dt),
        "righting_moment": lambda: validate._righting(sc, dt),
        "static_equilibrium": lambda: validate._static_equilibrium(sc, dt),
        "drag_axial": lambda: validate._drag_axial(sc, dt, validate.TRIAL_S),
        "drag_crossflow": lambda: validate._drag_crossflow(sc, dt, validate.TRIAL_S),
        "yaw_damping": lambda: validate._yaw_damping(sc, dt, 5.0),
        "kirchhoff_coast": lambda: validate._kirchhoff(sc, dt, 3.0),
        "snatch_peak": lambda: validate._snatch(sc, dt),
        "pendulum": lambda: validate._pendulum(sc, dt, on=True) + validate._pendulum(sc, dt, on=False),
    }[family]
    page = _block("validation.md", "validate").splitlines()
    rows = to_markdown(make()).splitlines()[2:]
    assert rows
    for line in rows:
        assert line in page, f"docs/validation.md no longer reads {line!r}: run scripts/validation_doc.py"
