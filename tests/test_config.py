"""Scenario files: validation into frozen objects, the reference page, shipped scenarios."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from uuvtransport.config.schema import (
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    reference_markdown,
    scenario_to_toml,
)
from uuvtransport.paths import resource_path

PAPER = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]


def test_paper_scenarios_ship_and_validate():
    shipped = {p.stem for p in resource_path("scenarios").glob("*.toml")}
    assert set(PAPER) <= shipped
    for name in PAPER:
        sc = load_scenario(name)
        assert sc.name == name
        assert sc.planner.start_m == (0.0, 0.0, 0.0) and sc.planner.goal_m == (50.0, 50.0, 30.0)
    assert load_scenario("double_lift").payload.variant == "double"
    assert load_scenario("dense_disturbance").disturbance.amplitude_n > 0
    assert sum(o.motion != "static" for o in load_scenario("dynamic_obstacles").obstacles) == 2
    assert sum(o.motion == "static" for o in load_scenario("dynamic_obstacles").obstacles) == 10


def test_config_is_frozen():
    sc = parse_scenario({}, "x.toml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.seed = 3  # type: ignore[misc]


@pytest.mark.parametrize("name", PAPER)
def test_resolved_scenario_round_trips_through_toml(name):
    sc = load_scenario(name)
    again = parse_scenario(tomllib.loads(scenario_to_toml(sc)), sc.source)
    assert again == sc


def test_obstacle_defaults_come_from_shape_and_planner():
    sc = parse_scenario(
        {"planner": {"rho0": 2.0}, "obstacles": [{"name": "c", "shape": "cone", "size_m": [1, 1, 2]}]},
        "x.toml",
    )
    o = sc.obstacles[0]
    assert o.exponents == (1.0, 1.0, 0.5) and o.rho0 == 2.0 and o.sigma0 == sc.planner.sigma0


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"seed": True}, "seed"),
        ({"sim": {"log_rate_hz": 7.0}}, "sim.log_rate_hz"),
        ({"cable": {"axial_stiffness_n": 5e6}}, "sim.timestep_s"),
        ({"cable": {"length_m": 1.0}}, "cable.length_m"),
        ({"obstacles": [{"name": "a"}, {"name": "a"}]}, "obstacles[1].name"),
        (
            {
                "obstacles": [
                    {"name": "a", "motion": "path", "path_times_s": [0, 1], "path_points_m": [[0, 0, 0]]}
                ]
            },
            "obstacles[0].path_points_m",
        ),
        ({"obstacles": [{"name": "a", "motion": "circular"}]}, "obstacles[0].angular_rate_rad_s"),
        ({"events": [{"type": "cable_break", "time_s": 5.0, "vehicle": 7}]}, "events[0].vehicle"),
        (
            {
                "events": [
                    {"type": "cable_break", "time_s": 5.0, "vehicle": 1},
                    {"type": "cable_break", "time_s": 2.0, "vehicle": 2},
                ]
            },
            "events[1].time_s",
        ),
        (
            {"duration_s": 10.0, "events": [{"type": "thruster_gain", "time_s": 50.0, "vehicle": 1}]},
            "events[0].time_s",
        ),
        ({"obstacles": {"name": "a"}}, "obstacles"),
    ],
)
def test_invalid_fields_name_their_key(data, key):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "bad.toml")
    assert info.value.key == key
    assert str(info.value).startswith("bad.toml: ")


def test_reference_page_is_current():
    page = resource_path("scenarios").parent / "docs" / "scenario-reference.md"
    if not page.exists():
        pytest.skip("docs/ is not shipped in the wheel; checked in the source tree")
    assert page.read_text().strip() == reference_markdown().strip(), (
        "regenerate with: python -m uuvtransport.config.schema > docs/scenario-reference.md"
    )


def test_every_field_is_documented_with_a_unit():
    import typing

    seen = []

    def walk(cls):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if f.metadata.get("internal"):
                continue
            tp = hints[f.name]
            if dataclasses.is_dataclass(tp):  # a [table]
                walk(tp)
                continue
            args = typing.get_args(tp)
            if typing.get_origin(tp) is tuple and args and dataclasses.is_dataclass(args[0]):  # [[array]]
                walk(args[0])
                continue
            # every leaf field: a unit ("" for dimensionless) and a meaning, for the reference page
            assert "unit" in f.metadata and f.metadata["doc"], f"{cls.__name__}.{f.name}"
            seen.append(f"{cls.__name__}.{f.name}")

    walk(Scenario)
    assert {
        "SimConfig.timestep_s",
        "ObstacleConfig.center_m",
        "EventConfig.time_s",
        "ControllerConfig.k_a",
    } <= set(seen)
    text = reference_markdown()
    for section in (
        "[sim]",
        "[water]",
        "[vehicle]",
        "[payload]",
        "[cable]",
        "[formation]",
        "[planner]",
        "[controller]",
        "[disturbance]",
        "[[obstacles]]",
        "[[events]]",
    ):
        assert section in text


def test_reference_rows_have_five_cells():
    """A bare | inside a unit or meaning (|e_ij|, "N | m") would split a row of the generated table."""
    import re

    rows = [ln for ln in reference_markdown().splitlines() if ln.startswith("| `")]
    assert rows
    for row in rows:
        assert len(re.split(r"(?<!\\)\|", row)) == 7, row
