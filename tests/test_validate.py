"""`uuvtransport validate --fast`: every physics case passes, the report has its keys, the controls miss."""

from __future__ import annotations

import json

import pytest

from uuvtransport.cli import main
from uuvtransport.config.schema import load_scenario, trimmed_masses
from uuvtransport.validation.cases import run_cases

KEYS = {"case", "quantity", "simulated", "expected", "rel_error", "band", "timestep_s", "passed"}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("validate")
    rc = main(["validate", "--fast", "--json", str(out / "v.json"), "--md", str(out / "validation.md")])
    return rc, json.loads((out / "v.json").read_text()), (out / "validation.md").read_text()


def test_fast_validation_passes_and_writes_its_reports(report):
    rc, doc, md = report
    assert rc == 0
    assert set(doc) == {"cases", "added_mass"}
    assert all(set(c) == KEYS for c in doc["cases"])
    assert all(c["passed"] for c in doc["cases"])
    assert len(doc["added_mass"]["hull"]) == 6 and len(doc["added_mass"]["payload"]) == 6
    assert doc["added_mass"]["payload"][2] == pytest.approx(32.66, abs=0.01)
    assert md.count("\n") == len(doc["cases"]) + 2


def test_every_family_of_cases_is_there(report):
    names = {c["case"].split()[0] for c in report[1]["cases"]}
    assert names == {
        "added_mass_formula",
        "added_mass_step",
        "displacement",
        "righting_moment",
        "static_equilibrium",
        "drag_axial",
        "drag_crossflow",
        "yaw_damping",
        "kirchhoff_coast",
        "coefficient_method",
        "snatch_peak",
        "pendulum",
        "catenary_sag",
        "cable_massless_limit",
    }


def test_without_the_option_the_step_response_misses_by_the_added_mass(report):
    """The control rows: F/m instead of F/(m + m_A), far outside the 1 % band (they pass by missing)."""
    off = [c for c in report[1]["cases"] if "option off" in c["case"]]
    assert len(off) >= 8
    assert all(c["rel_error"] > 0.03 for c in off)
    heave = next(c for c in off if c["case"].startswith("added_mass_step payload z"))
    m_payload = trimmed_masses(load_scenario("single_lift"))[1] - 20.0 / 9.81  # ballasted neutral
    assert heave["rel_error"] == pytest.approx(32.66 / m_payload, rel=0.01)  # a = F/m: off by m_A/m


def test_a_failing_case_fails_the_command(monkeypatch, capsys):
    import uuvtransport.validation.command as v

    rows, terms = run_cases(fast=True)
    bad = [rows[0].__class__(**{**rows[0].__dict__, "passed": False}), *rows[1:]]
    monkeypatch.setattr(v, "run_cases", lambda fast: (bad, terms))
    assert main(["validate", "--fast"]) == 1
    assert "| NO |" in capsys.readouterr().out
