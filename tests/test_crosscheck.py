"""`uuvtransport validate --crosscheck`: the cables with mass against MoorDyn and the added mass against
Capytaine (docs/validation.md, "Cross-checks"). The rows that need the optional extra `crosscheck`
(MoorDyn) run only where it is installed (.ci/run installs it); the Capytaine rows read the cached file."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uuvtransport import cli
from uuvtransport.reference.hydro import added_mass
from uuvtransport.validation import crosscheck


def test_capytaine_data_converge_on_lambs_added_mass():
    """The cached Capytaine results (scripts/capytaine_added_mass.py) converge, mesh by mesh, on Lamb's
    ellipsoid added mass (reference.hydro, the formula the simulation uses): the finest mesh is the
    closest, the error falls by about half between the two finest (fourfold the panels), and the
    extrapolation lands within 1 %.
    Two independent methods (a boundary-element solution of the potential flow, Lamb's closed form) of
    the same theory."""
    data = crosscheck.capytaine_data()
    assert data["capytaine"] == "3.0.0" and data["free_surface"].startswith("none")
    for body in data["bodies"].values():
        lamb = added_mass(np.asarray(body["semi_axes_m"]), data["rho_kg_m3"])
        big = np.abs(lamb) > 1e-3 * np.abs(lamb).max()
        errors = [np.abs(np.asarray(m["added_mass"])[big] / lamb[big] - 1.0) for m in body["meshes"]]
        assert [m["panels"] for m in body["meshes"]] == sorted(m["panels"] for m in body["meshes"])
        for coarse, fine in zip(errors, errors[1:], strict=False):
            assert (fine < coarse).all(), errors
        assert (errors[-1] <= 0.65 * errors[-2]).all(), (
            errors
        )  # first order in the panel size, as extrapolated
        ext = crosscheck.extrapolated(body["meshes"])[big]
        assert np.abs(ext / lamb[big] - 1.0).max() < 0.01


def test_crosscheck_without_the_extra_is_refused_by_name(monkeypatch, capsys):
    monkeypatch.setattr(crosscheck, "missing", lambda: ["moordyn"])
    assert cli.main(["validate", "--crosscheck"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "moordyn" in err[0] and "crosscheck" in err[0]


def test_fast_crosscheck_passes(tmp_path):
    """The fast form against MoorDyn (statics and the sudden pull at the shipped step) and Capytaine:
    every row within its band, and the JSON report in the contract's shape."""
    pytest.importorskip("moordyn")
    pytest.importorskip("capytaine")
    out = tmp_path / "x.json"
    assert crosscheck.main(fast=True, json_path=str(out)) == 0
    rows = json.loads(out.read_text())["cases"]
    keys = {"case", "quantity", "simulated", "expected", "rel_error", "band", "timestep_s", "passed"}
    assert rows and all(set(r) == keys for r in rows)
    cases = {r["case"].split()[0] for r in rows}
    assert {"capytaine", "moordyn_statics", "moordyn_pull"} <= cases
    pull = [r for r in rows if r["case"] == "moordyn_pull" and r["quantity"].startswith("peak")]
    assert pull and all(math.isfinite(r["simulated"]) and r["rel_error"] < 0.1 for r in pull)
