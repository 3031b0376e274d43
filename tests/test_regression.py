"""The cable-tension regression suite (issue 6): fast cases by default, the whole suite as `slow`.

Also shows that the suite can fail (a weakened controller breaks named cases' bounds), that a case
is deterministic (same seed: same summary and bit-identical log), and that the bounds files say
where each number came from.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import shutil
import tomllib

import numpy as np
import pytest

from uuvtransport.config.schema import EventConfig, Scenario, load_scenario
from uuvtransport.io.log import read_run
from uuvtransport.regression.suite import (
    FAST_MAX_DURATION_S,
    GOAL_PROGRESS_MARGIN,
    LOWER_MARGINS,
    MARGINS,
    cases_dir,
    compare,
    format_table,
    list_cases,
    run_case,
    run_suite,
)
from uuvtransport.sim.loop import run

CASES = list_cases()
# every event type the scenario schema offers
EVENT_TYPES = set(next(f for f in dataclasses.fields(EventConfig) if f.name == "type").metadata["choices"])


def _bounds(case: str) -> dict:
    return tomllib.loads((cases_dir() / f"{case}.bounds.toml").read_text())


FAST = [c for c in CASES if _bounds(c).get("fast")]


def _explain(result) -> str:
    return "\n".join(
        f"{r.metric}: measured {r.measured}, bound {r.bound} ({r.margin})" for r in result.failures
    )


# ------------------------------------------------------------------------------ the cases themselves


@pytest.fixture(scope="module")
def case_result():
    """`case_result(name)`: the case run once in this process (`run_case`), shared by the tests below."""
    return functools.cache(run_case)


@pytest.mark.parametrize("case", FAST)
def test_fast_case_within_bounds(case, case_result):
    result = case_result(case)
    assert result.passed, f"{case} is outside its bounds:\n{_explain(result)}"


@pytest.mark.slow
def test_whole_suite_within_bounds(tmp_path):
    out = tmp_path / "results.json"
    suite = run_suite(json_path=out, jobs=2)
    table = format_table(suite)
    print(table)
    assert suite.passed, table
    data = json.loads(out.read_text())
    assert data["passed"] and [c["case"] for c in data["cases"]] == CASES


# ------------------------------------------------------------------------------ the suite's files


def test_cases_cover_every_event_type_with_both_payloads():
    scenarios = {c: load_scenario(cases_dir() / f"{c}.toml") for c in CASES}
    seen = {e.type for sc in scenarios.values() for e in sc.events}
    assert seen == EVENT_TYPES
    assert any(sc.disturbance.amplitude_n > 0 for sc in scenarios.values())
    assert {sc.payload.variant for sc in scenarios.values()} == {"single", "double"}
    for c, sc in scenarios.items():
        assert not sc.obstacles, c
        assert 20.0 <= sc.duration_s <= 60.0, c
        assert all(e.time_s >= 15.0 for e in sc.events), f"{c}: an event before the formation has settled"
        assert sc.controller.kind == "paper_tuned", c
        assert sc.description, c
    assert {"snatch_single", "snatch_double", "cable_break_single", "cable_break_overload"} <= set(CASES)


@pytest.mark.parametrize("case", CASES)
def test_bounds_file_states_where_each_number_came_from(case):
    b = _bounds(case)
    sc = load_scenario(cases_dir() / f"{case}.toml")
    assert b["case"] == case and b["seed"] == sc.seed and b["duration_s"] == sc.duration_s
    assert b["generated"] and b["generated_by"].endswith("--update-bounds")
    assert isinstance(b["fast"], bool) and (not b["fast"] or sc.duration_s <= FAST_MAX_DURATION_S)
    assert b["expect"]["status"] in ("timeout", "cable_broken")
    assert (b["expect"]["status"] == "cable_broken") == bool(b["expect"]["cable_breaks"])
    assert len([k for k in b["metrics"] if k.startswith("recovery_time_s.")]) == len(sc.events)
    for name, m in b["metrics"].items():
        assert {"measured", "margin", "bound"} <= set(m), name
        if m["bound"] == "none":
            assert m["measured"] == "none", name
            continue
        base = name.split(".")[0]
        if base == "final_goal_distance_m":
            a, c = GOAL_PROGRESS_MARGIN
            start_goal = math.dist(sc.planner.start_m, sc.planner.goal_m)
            expected = m["measured"] + a * (start_goal - m["measured"]) + c
        else:
            scale, slack, _ = MARGINS[base]
            expected = m["measured"] * scale + slack
        if base == "slack_intervals":
            assert m["bound"] == math.floor(expected), name
        else:
            assert m["bound"] == pytest.approx(expected, abs=2e-4), name
        assert m["bound"] > m["measured"], name
        # the two-sided figures (and only they) have a lower bound
        assert ("lower" in m) == (base in LOWER_MARGINS), name
        if base in LOWER_MARGINS:
            assert m["lower"] == pytest.approx(m["measured"] * LOWER_MARGINS[base], abs=2e-4), name
            assert m["lower"] <= m["measured"], name


def test_compare_judges_each_figure():
    bounds = {
        "expect": {"status": "timeout", "cable_breaks": []},
        "metrics": {
            "peak_tension_n": {"measured": 10.0, "bound": 17.5},
            "recovery_time_s.1_cable_snatch": {"measured": 2.0, "bound": 3.5},
            "recovery_time_s.2_thruster_gain": {"measured": "none", "bound": "none"},
        },
    }
    good = {
        "status": "timeout",
        "cable_breaks": [],
        "peak_tension_n": 17.5,
        "recovery_time_s.1_cable_snatch": 3.0,
        "recovery_time_s.2_thruster_gain": None,
        "start_goal_distance_m": 87.0,
    }
    assert all(r.passed for r in compare("x", good, bounds))
    bad = {
        **good,
        "status": "cable_broken",
        "peak_tension_n": 17.6,
        "recovery_time_s.1_cable_snatch": None,  # recovered then, not now
    }
    failed = {r.metric for r in compare("x", bad, bounds) if not r.passed}
    assert failed == {"status", "peak_tension_n", "recovery_time_s.1_cable_snatch"}
    # a two-sided figure fails below its lower bound too, and passes on it
    two_sided = {**bounds, "metrics": {**bounds["metrics"]}}
    two_sided["metrics"]["peak_tension_n"] = {"measured": 10.0, "bound": 17.5, "lower": 8.0}
    assert all(r.passed for r in compare("x", {**good, "peak_tension_n": 8.0}, two_sided))
    low = [r.metric for r in compare("x", {**good, "peak_tension_n": 7.9}, two_sided) if not r.passed]
    assert low == ["peak_tension_n"]
    missing = {k: v for k, v in good.items() if k != "peak_tension_n"} | {"new_figure_n": 1.0}
    failed = {r.metric for r in compare("x", missing, bounds) if not r.passed}
    assert failed == {"peak_tension_n", "new_figure_n"}


@pytest.mark.parametrize("case", CASES)
def test_a_five_percent_shift_of_sustained_tension_either_way_is_reported(case):
    """The sustained tension is two-sided: the case's own measured figures pass its bounds, and the same
    figures with the sustained tension 5 % higher or 5 % lower fail on exactly that figure (a tension
    readout scaled by 1.05, or a load that moved to another cable, is a change to review)."""
    b = _bounds(case)
    sc = load_scenario(cases_dir() / f"{case}.toml")
    measured = {k: (None if m["measured"] == "none" else m["measured"]) for k, m in b["metrics"].items()}
    start_goal = math.dist(sc.planner.start_m, sc.planner.goal_m)
    measured |= dict(b["expect"]) | {"start_goal_distance_m": start_goal}
    assert all(r.passed for r in compare(case, measured, b))
    key = "sustained_tension_after_settle_n"
    for f in (1.05, 0.95):
        failed = [r.metric for r in compare(case, {**measured, key: measured[key] * f}, b) if not r.passed]
        assert failed == [key], (f, failed)


def test_update_bounds_regenerates_and_keeps_settings(tmp_path, capsys):
    for suffix in (".toml", ".bounds.toml"):
        shutil.copy(cases_dir() / f"mass_step_down{suffix}", tmp_path / f"mass_step_down{suffix}")
    p = tmp_path / "mass_step_down.bounds.toml"
    old = tomllib.loads(p.read_text())
    text = p.read_text().replace(f"settle_s = {old['settle_s']!r}", "settle_s = 16.0")
    text = text.replace('status = "timeout"', 'status = "cable_broken"')  # a hand-stated outcome
    for k in old["metrics"]:
        text = text.replace(f"bound = {old['metrics'][k]['bound']!r}", "bound = 0.0", 1)
    p.write_text(text)
    assert not run_suite(directory=tmp_path, jobs=1).passed  # bounds of 0 and a wrong outcome
    capsys.readouterr()
    suite = run_suite(directory=tmp_path, update_bounds=True, jobs=1, quiet=False)
    assert f"mass_step_down: rewrote {p}" in capsys.readouterr().err  # it names the file it rewrites
    new = tomllib.loads(p.read_text())
    assert new["settle_s"] == 16.0 and new["fast"] == old["fast"]
    assert new["expect"]["status"] == "cable_broken"  # kept: outcomes are not regenerated away
    assert [r.metric for r in suite.cases[0].failures] == ["status"]
    assert all(new["metrics"][k]["bound"] != 0.0 for k in new["metrics"] if k.startswith("peak"))


def test_command_line_prints_the_table_and_writes_json(tmp_path, cli):
    out = tmp_path / "r.json"
    p = cli("regression", "--json", out, "--out", tmp_path / "runs", "-j", "1", "snatch_single")
    assert p.code == 0, p.err
    text = p.out
    assert "snatch_single" in text and "all within bounds" in text and "measured" in text
    rows = json.loads(out.read_text())["cases"][0]["rows"]
    assert {r["metric"] for r in rows} >= {"status", "peak_tension_n", "recovery_time_s.1_cable_snatch"}
    assert (tmp_path / "runs" / "snatch_single" / "run.mcap").is_file()


def test_command_line_refuses_an_unknown_case(cli, tmp_path):
    p = cli("regression", "--json", tmp_path / "r.json", "no_such_case")
    assert p.code == 2
    assert len(p.err_lines) == 1 and "no_such_case" in p.err_lines[0]
    assert not (tmp_path / "r.json").exists()


# ------------------------------------------------------------------------------ the suite can fail


def _weak_baseline(sc: Scenario) -> Scenario:
    """The PD baseline with low gains instead of the paper's controller."""
    return dataclasses.replace(
        sc, controller=dataclasses.replace(sc.controller, kind="baseline", baseline_kp=2.0, baseline_kd=3.0)
    )


def _weak_k_a(sc: Scenario) -> Scenario:
    """The paper's controller with k_a cut by 10×."""
    return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, k_a=sc.controller.k_a / 10))


def test_weakened_controller_fails_named_cases():
    suite = run_suite(["snatch_single", "mass_step_up"], transform=_weak_baseline, jobs=1)
    assert suite.failed_cases() == ["snatch_single", "mass_step_up"]
    for c in suite.cases:
        failed = {r.metric for r in c.failures}
        assert {"max_edge_error_after_settle_m", "rms_edge_error_after_settle_m"} <= failed, c.case
        assert "final_goal_distance_m" in failed, c.case


def _flipped_current(sc: Scenario) -> Scenario:
    """The case with every scheduled current applied the other way (a sign bug in the event's vector)."""
    events = tuple(dataclasses.replace(e, vector=tuple(-v for v in e.vector)) for e in sc.events)
    return dataclasses.replace(sc, events=events)


def test_a_current_event_is_in_the_fast_cases_and_a_flipped_current_fails_it(case_result):
    """A current event runs in the default suite (current_gust, 25 s), and a gust applied with the wrong
    sign fails it: the load it moves off the cables is a change, caught by the two-sided sustained
    tension although every one-sided figure (error, goal distance, slack) stays within its bound."""
    fast_events = {e.type for c in FAST for e in load_scenario(cases_dir() / f"{c}.toml").events}
    assert "current_gust" in fast_events
    assert case_result("current_gust").passed
    flipped = run_case("current_gust", transform=_flipped_current)
    assert "sustained_tension_after_settle_n" in {r.metric for r in flipped.failures}, _explain(flipped)


@pytest.mark.slow
def test_cutting_k_a_fails_named_cases():
    suite = run_suite(transform=_weak_k_a, jobs=2)
    failed = set(suite.failed_cases())
    assert {"mass_step_up", "snatch_single", "current_gust", "combined_single"} <= failed, format_table(suite)


# ------------------------------------------------------------------------------ determinism


def _without_wall(s: dict) -> dict:
    return {k: v for k, v in s.items() if k not in ("wall_time_s", "realtime_factor")}


def test_same_seed_gives_identical_summary_and_log(tmp_path):
    sc = load_scenario(cases_dir() / "combined_double.toml")  # events and random disturbances
    a = run(sc, tmp_path / "a", progress=False)
    b = run(sc, tmp_path / "b", progress=False)
    assert _without_wall(a.summary) == _without_wall(b.summary)
    ra, rb = read_run(a.mcap_path), read_run(b.mcap_path)
    n = 0
    for f in dataclasses.fields(ra):
        x, y = getattr(ra, f.name), getattr(rb, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f.name  # bit for bit
            n += 1
        elif f.name == "metadata":
            for key in set(x) - {"summary", "run"}:
                assert x[key] == y[key], key
        else:
            assert x == y, f.name
    assert n >= 20
    assert len(ra.t) == math.ceil(sc.duration_s * sc.sim.log_rate_hz - 1e-9)


def test_results_do_not_depend_on_the_process_pool(case_result):
    names = ["snatch_double", "cable_break_overload"]
    assert set(names) <= set(FAST)  # run in this process by test_fast_case_within_bounds too
    pooled = run_suite(names, jobs=2)
    alone = [case_result(n) for n in names]
    for p, q in zip(pooled.cases, alone, strict=True):
        assert p.case == q.case
        assert [(r.metric, r.measured) for r in p.rows] == [(r.metric, r.measured) for r in q.rows]
        assert _without_wall(p.summary) == _without_wall(q.summary)
