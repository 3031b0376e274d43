"""Controller kinds say what they are: `paper` is the paper's law and gains, `paper_tuned` the retuned one.

Each kind's gain defaults, a scenario's explicit keys over them, the renamed ablations, the paper's
L-scaled coordinates for ϕ (method.md §1, §3), and the additions a run reports (summary.json, the
log's `run` record).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from uuvtransport.config.schema import (
    CONTROLLER_KIND_DEFAULTS,
    ControllerConfig,
    ScenarioError,
    controller_additions,
    load_scenario,
)
from uuvtransport.control.adaptive_nn import PaperGains, phi_gain_diagonal
from uuvtransport.control.interface import VehicleDesign
from uuvtransport.io.log import read_run
from uuvtransport.reference import control as ref
from uuvtransport.sim.build import make_controller
from uuvtransport.sim.loop import run

PAPER_SEC5 = {"k_a": 5.0, "k_v": 1.0, "k_m": 0.5, "k_c": 1.0, "k_o": 0.0, "adapt_gain": 10.0, "nn_gain": 1.0}


def test_paper_kind_is_the_papers_law_and_gains_with_nothing_added() -> None:
    c = load_scenario("single_lift", overrides={"controller.kind": "paper"}).controller
    for key, value in PAPER_SEC5.items():
        assert getattr(c, key) == value, key
    assert c.adapt_leak == 0.0 and c.adapt_deadzone == 0.0 and c.adapt_coordinates == "paper"
    assert controller_additions(c) == []
    law = make_controller(load_scenario("single_lift", overrides={"controller.kind": "paper"})).law
    g = law.kernel_gains
    assert (g.k_a, g.k_v, g.k_m, g.k_c, g.k_o, g.phi_leak, g.s) == (5.0, 1.0, 0.5, 1.0, 0.0, 0.0, 1.0)
    assert c.roll_compensation == 0.0 and g.roll_comp == 0.0  # the paper's model has no roll
    assert law.use_nn and law.adapt
    # Λ = 10 I on the paper's ϕ: 10/16 on six entries of the unscaled ϕ, 10/4 on four (L = 0.5 m)
    assert sorted(g.lam.tolist()) == [0.625] * 6 + [2.5] * 4 + [10.0] * 2


def test_shipped_scenarios_run_the_tuned_kind_with_its_additions() -> None:
    for name in ("single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"):
        c = load_scenario(name).controller
        assert c.kind == "paper_tuned", name
        got = (c.k_a, c.k_v, c.k_m, c.k_c, c.k_o, c.adapt_leak, c.adapt_coordinates, c.roll_compensation)
        assert got == (50.0, 2.0, 0.18, 0.3, 0.4, 0.3, "paper", 1.0), name
        adds = controller_additions(c)
        assert any("adapt_leak 0.3" in a for a in adds) and any("k_o 0.4" in a for a in adds), adds
        assert any(a.startswith("k_a 50") for a in adds) and not any("unscaled" in a for a in adds), adds
        assert any(a.startswith("k_m 0.18") for a in adds), adds
        assert any(a.startswith("roll compensation roll_compensation 1") for a in adds), adds
        g = make_controller(load_scenario(name)).law.kernel_gains
        assert g.roll_comp == 1.0
        paper = make_controller(load_scenario(name, overrides={"controller.kind": "paper"})).law.kernel_gains
        assert np.array_equal(g.lam, paper.lam)  # Λ = 10 I in the paper's coordinates, as the paper's law


def test_a_scenarios_explicit_gains_override_its_kinds() -> None:
    sc = load_scenario("single_lift", overrides={"controller.kind": "paper", "controller.k_a": 7.0})
    assert sc.controller.k_a == 7.0 and sc.controller.k_v == 1.0
    assert controller_additions(sc.controller) == ["k_a 7 (paper 5)"]
    sc = load_scenario("single_lift", overrides={"controller.adapt_leak": 0.0})
    assert (
        sc.controller.kind == "paper_tuned" and sc.controller.adapt_leak == 0.0 and sc.controller.k_a == 50.0
    )


def test_replacing_the_kind_takes_the_new_kinds_defaults_and_keeps_explicit_gains() -> None:
    tuned = load_scenario("single_lift").controller
    paper = dataclasses.replace(tuned, kind="paper")
    assert all(getattr(paper, k) == v for k, v in CONTROLLER_KIND_DEFAULTS["paper"].items())
    mine = dataclasses.replace(dataclasses.replace(tuned, k_a=9.0), kind="paper")
    assert mine.k_a == 9.0 and mine.k_c == 1.0
    assert ControllerConfig(kind="paper_tuned") == tuned
    # the defaults are plain numbers to every reader
    assert json.dumps([tuned.k_a, paper.adapt_coordinates]) == '[50.0, "paper"]'


@pytest.mark.parametrize(
    "old,new", [("paper_no_nn", "paper_tuned_no_nn"), ("paper_no_adapt", "paper_tuned_no_adapt")]
)
def test_old_ablation_names_are_errors_naming_the_new_ones(old: str, new: str) -> None:
    with pytest.raises(ScenarioError, match=f"controller.kind: '{old}' was renamed '{new}'"):
        load_scenario("single_lift", overrides={"controller.kind": old})


def test_a_renamed_kind_built_past_the_loader_is_refused() -> None:
    sc = load_scenario("single_lift")
    bad = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind="paper_no_nn"))
    with pytest.raises(ValueError, match="'paper_no_nn' was renamed 'paper_tuned_no_nn'"):
        make_controller(bad)


def test_ablations_are_the_tuned_law_minus_one_part() -> None:
    for kind, nn, adapt in (("paper_tuned_no_nn", False, True), ("paper_tuned_no_adapt", True, False)):
        sc = load_scenario("single_lift", overrides={"controller.kind": kind})
        law = make_controller(sc).law
        assert (law.use_nn, law.adapt) == (nn, adapt), kind
        g = law.kernel_gains
        assert (g.k_a, law.phi_leak, g.k_o, g.roll_comp) == (50.0, 0.3, 0.4, 1.0), kind


def test_safeguards_are_scenario_keys() -> None:
    on = make_controller(load_scenario("single_lift")).law
    assert on.freeze_when_saturated and on.pitch_guard == pytest.approx(np.radians(60.0))
    assert on.cos_floor == pytest.approx(np.cos(on.design.max_pitch_rad))
    off = make_controller(
        load_scenario(
            "single_lift",
            overrides={
                "controller.freeze_when_saturated": False,
                "controller.pitch_guard": False,
                "controller.cos_floor": 0.2,
            },
        )
    ).law
    assert not off.freeze_when_saturated and off.pitch_guard == np.inf and off.cos_floor == 0.2


def test_paper_coordinates_are_the_same_model_with_the_papers_gain() -> None:
    """Y' ϕ' = Y ϕ for the paper's ϕ' = (m, I1/L², I2/L², D̄11, D̄12/L, ...) and Y' = Y diag(L^e); an
    Euler step of ϕ̂' by -Λ Y'ᵀṽ, mapped back, is the step `phi_gain_diagonal` gives ϕ̂."""
    rng = np.random.default_rng(3)
    design = VehicleDesign()
    L = design.hand_offset_m
    k = 4
    th, ph = rng.uniform(-0.8, 0.8, k), rng.uniform(-np.pi, np.pi, k)
    J, Jd = ref.hand_jacobians(th, ph, rng.normal(size=k), rng.normal(size=k), L)
    Y = ref.regressor(J, Jd, rng.normal(size=(k, 3)), rng.normal(size=(k, 3)), rng.normal(size=(k, 3)))
    phi = ref.design_phi(design) + rng.uniform(0.0, 1.0, 12)
    m, i1, i2 = phi[:3]
    d = phi[3:].reshape(3, 3)
    phi_paper = np.array(
        [m, i1 / L**2, i2 / L**2, d[0, 0], d[0, 1] / L, d[0, 2] / L, d[1, 0] / L, d[1, 1] / L**2]
        + [d[1, 2] / L**2, d[2, 0] / L, d[2, 1] / L**2, d[2, 2] / L**2]
    )
    scale = phi / phi_paper  # L^e
    Y_paper = Y * scale
    np.testing.assert_allclose(Y_paper @ phi_paper, Y @ phi, rtol=1e-12)
    vt = rng.normal(size=(k, 3))
    step_paper = -10.0 * np.einsum("kij,ki->kj", Y_paper, vt) * scale  # dϕ̂' mapped back to ϕ̂
    step = -phi_gain_diagonal(10.0, L, "paper") * np.einsum("kij,ki->kj", Y, vt)
    np.testing.assert_allclose(step, step_paper, rtol=1e-12)
    for coords in ("paper", "unscaled"):
        assert np.array_equal(phi_gain_diagonal(10.0, L, coords), ref.phi_gain_diagonal(10.0, L, coords))
    assert np.array_equal(phi_gain_diagonal(10.0, L, "unscaled"), np.full(12, 10.0))
    with pytest.raises(ValueError, match="coordinates"):
        phi_gain_diagonal(10.0, L, "scaled")
    assert PaperGains().coordinates == "paper"


def test_a_run_reports_its_controllers_additions(tmp_path) -> None:
    """summary.json and the log's `run` record list what the kind adds to the paper's law: none for
    `paper`, the σ term and the orientation term for `paper_tuned`."""
    expect = {
        "paper": [],
        "paper_tuned": controller_additions(load_scenario("single_lift").controller),
    }
    for kind, adds in expect.items():
        sc = load_scenario("single_lift", overrides={"controller.kind": kind})
        r = run(sc, tmp_path / kind, duration=0.5, progress=False)
        assert r.summary["controller"] == kind
        assert r.summary["controller_additions"] == adds
        on_disk = json.loads((tmp_path / kind / "summary.json").read_text())
        assert on_disk["controller_additions"] == adds
        assert (
            json.loads(read_run(tmp_path / kind / "run.mcap").metadata["run"]["controller_additions"]) == adds
        )
    assert expect["paper_tuned"]
