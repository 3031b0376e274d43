"""Broken scenario files are refused cleanly (issue 6, item 5): a hypothesis property test.

Start from a valid shipped scenario (single_lift, resolved to TOML, plus a few valid events), break
it in one way that makes it invalid (a wrong type, NaN or infinity, a value out of range, a
choice not offered, an unknown key, events out of time order or after the run's end, a break of
cable 0 or 5, a cross-field rule, or a file that is not TOML at all), and check that both
`uuvtransport check FILE` and `uuvtransport run FILE --out DIR` exit with status 2 and one line
on stderr naming the file and the key, no traceback, and no output folder.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
import tomllib
import typing
from pathlib import Path
from typing import Any

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uuvtransport.config import schema as config

Vec3 = tuple[float, float, float]
TABLES = {f.name: typing.get_type_hints(config.Scenario)[f.name] for f in dataclasses.fields(config.Scenario)}
TABLES = {k: v for k, v in TABLES.items() if dataclasses.is_dataclass(v)}  # sim, water, ..., disturbance

VALID_EVENTS = [
    {"type": "cable_snatch", "time_s": 20.0, "vehicle": 1, "value": 0.4, "ramp_s": 0.5, "duration_s": 1.0},
    {"type": "payload_mass_step", "time_s": 30.0, "value": 5.0},
    {"type": "thruster_gain", "time_s": 40.0, "vehicle": 3, "value": 0.5},
    {"type": "cable_break", "time_s": 50.0, "vehicle": 2},
]


def _base() -> dict[str, Any]:
    data = tomllib.loads(config.scenario_to_toml(config.load_scenario("single_lift")))
    data["events"] = [dict(e) for e in VALID_EVENTS]
    return data


BASE = _base()
config.parse_scenario(BASE, "base.toml")  # the starting point is valid


# ------------------------------------------------------------------------------ the TOML writer

to_toml = tomli_w.dumps  # the package's writer too (config.schema, regression.bounds)


assert tomllib.loads(to_toml(BASE)) == BASE


# ------------------------------------------------------------------------------ where a field lives


@dataclasses.dataclass(frozen=True)
class Spot:
    """A field of the scenario: its location in the parsed dict, its key as the loader names it."""

    path: tuple[Any, ...]  # e.g. ("sim", "timestep_s"), ("events", 1, "value"), ("seed",)
    key: str
    tp: Any
    meta: Any


def _fields(cls: type) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if not f.metadata.get("internal") and "unit" in f.metadata]


def _spots() -> list[Spot]:
    out = []
    for f in _fields(config.Scenario):
        out.append(Spot((f.name,), f.name, typing.get_type_hints(config.Scenario)[f.name], f.metadata))
    for table, cls in TABLES.items():
        hints = typing.get_type_hints(cls)
        for f in _fields(cls):
            out.append(Spot((table, f.name), f"{table}.{f.name}", hints[f.name], f.metadata))
    for arr, cls in (("events", config.EventConfig), ("obstacles", config.ObstacleConfig)):
        hints = typing.get_type_hints(cls)
        for i, item in enumerate(BASE[arr]):
            for f in _fields(cls):
                if f.name in item:
                    out.append(Spot((arr, i, f.name), f"{arr}[{i}].{f.name}", hints[f.name], f.metadata))
    return out


def _base_type(tp: Any) -> Any:
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) in (typing.Union, __import__("types").UnionType):
        return args[0]
    return tp


SPOTS = _spots()
SCALARS = [s for s in SPOTS if _base_type(s.tp) in (float, int, str, bool) or _base_type(s.tp) == Vec3]
NUMBERS = [s for s in SPOTS if _base_type(s.tp) in (float, int) or _base_type(s.tp) == Vec3]
FLOATS = [s for s in SPOTS if _base_type(s.tp) is float or _base_type(s.tp) == Vec3]
RANGED = [
    s
    for s in SPOTS
    if _base_type(s.tp) in (float, int) and (s.meta.get("lo") is not None or s.meta.get("hi") is not None)
]
CHOICES = [s for s in SPOTS if s.meta.get("choices")]


def _set(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> None:
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _copy() -> dict[str, Any]:
    return json.loads(json.dumps(BASE))


# ------------------------------------------------------------------------------ broken files


@st.composite
def wrong_type(draw):
    s = draw(st.sampled_from(SCALARS))
    tp = _base_type(s.tp)
    if tp in (float, int):
        bad = draw(st.sampled_from(["fast", True, [1.0, 2.0], {"x": 1}] + ([2.5] if tp is int else [])))
    elif tp is str:
        bad = draw(st.sampled_from([3, 1.5, True, ["a"]]))
    elif tp is bool:
        bad = draw(st.sampled_from(["yes", 1, 0.0]))
    else:  # a 3-vector
        bad = draw(
            st.sampled_from([[1.0, 2.0], [1.0, 2.0, 3.0, 4.0], "x", 1.0, [1.0, "a", 3.0], [True, 0.0, 0.0]])
        )
    d = _copy()
    _set(d, s.path, bad)
    return to_toml(d), s.key


@st.composite
def not_finite(draw):
    s = draw(st.sampled_from(FLOATS))
    bad = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
    d = _copy()
    if _base_type(s.tp) == Vec3:
        v = list(_get(d, s.path))
        v[draw(st.integers(0, 2))] = bad
        bad = v
    _set(d, s.path, bad)
    return to_toml(d), s.key


def _get(d: dict[str, Any], path: tuple[Any, ...]) -> Any:
    for p in path:
        d = d[p]
    return d


@st.composite
def out_of_range(draw):
    s = draw(st.sampled_from(RANGED))
    lo, hi, lo_open = s.meta.get("lo"), s.meta.get("hi"), s.meta.get("lo_open")
    sides = [x for x, ok in (("lo", lo is not None), ("hi", hi is not None)) if ok]
    side = draw(st.sampled_from(sides))
    step = draw(st.sampled_from([1e-3, 0.5, 10.0]))
    if _base_type(s.tp) is int:
        k = draw(st.sampled_from([1, 10, 1000]))
        bad = (lo if lo_open else lo - k) if side == "lo" else hi + k
    elif side == "lo":
        bad = lo if lo_open else lo - max(1.0, abs(lo)) * step
    else:
        bad = hi + max(1.0, abs(hi)) * step
    d = _copy()
    _set(d, s.path, bad)
    return to_toml(d), s.key


@st.composite
def bad_choice(draw):
    s = draw(st.sampled_from(CHOICES))
    d = _copy()
    _set(d, s.path, draw(st.sampled_from(["", "Paper", "none", "triple"])))
    return to_toml(d), s.key


@st.composite
def unknown_key(draw):
    where = draw(st.sampled_from([(), *((t,) for t in TABLES), ("events", 1), ("obstacles", 0)]))
    name = draw(st.sampled_from(["colour", "gain", "k_x", "timestep", "Seed"]))
    d = _copy()
    _get(d, where)[name] = draw(st.sampled_from([1, 1.5, "x", True]))
    key = (
        name if not where else (f"{where[0]}[{where[1]}].{name}" if len(where) == 2 else f"{where[0]}.{name}")
    )
    return to_toml(d), key


@st.composite
def events_out_of_order(draw):
    d = _copy()
    i = draw(st.integers(1, len(VALID_EVENTS) - 1))
    d["events"][i]["time_s"] = d["events"][i - 1]["time_s"] - draw(st.sampled_from([0.01, 5.0, 19.0]))
    return to_toml(d), f"events[{i}].time_s"


@st.composite
def event_after_the_end(draw):
    d = _copy()
    d["events"][-1]["time_s"] = d["duration_s"] + draw(st.sampled_from([0.001, 1.0, 1000.0]))
    return to_toml(d), f"events[{len(VALID_EVENTS) - 1}].time_s"


@st.composite
def missing_cable(draw):
    d = _copy()
    i = draw(st.integers(0, len(VALID_EVENTS) - 1))
    kind = draw(st.sampled_from(["cable_break", "cable_snatch", "thruster_gain", "cable_length_change"]))
    e = {"type": kind, "time_s": d["events"][i]["time_s"], "vehicle": draw(st.sampled_from([0, 5, -1, 99]))}
    if kind == "cable_snatch":
        e |= {"value": 0.3, "ramp_s": 0.5}
    if kind == "cable_length_change":
        e |= {"value": 0.3}
    d["events"][i] = e
    return to_toml(d), f"events[{i}].vehicle"


@st.composite
def cross_field(draw):
    d = _copy()
    case = draw(
        st.sampled_from(["gain", "snatch", "snatch_ramp", "mass", "rate", "log_rate", "cable", "type"])
    )
    if case == "gain":
        d["events"][2]["value"] = draw(st.sampled_from([1.5, -0.1, 100.0]))
        key = "events[2].value"
    elif case == "snatch":
        d["events"][0]["value"] = draw(st.sampled_from([0.0, -0.2, d["cable"]["length_m"], 10.0]))
        key = "events[0].value"
    elif case == "snatch_ramp":
        d["events"][0]["ramp_s"] = 0.0
        key = "events[0].ramp_s"
    elif case == "mass":
        d["events"][1]["value"] = 0.0
        key = "events[1].value"
    elif case == "rate":
        d["sim"]["control_rate_hz"] = draw(st.sampled_from([13.0, 33.0, 999.0]))
        key = "sim.control_rate_hz"
    elif case == "log_rate":
        d["sim"]["log_rate_hz"] = draw(st.sampled_from([3.0, 7.5]))
        key = "sim.log_rate_hz"
    elif case == "cable":
        d["cable"]["length_m"] = draw(st.sampled_from([0.5, 1.0, 1.45]))
        key = "cable.length_m"
    else:
        del d["events"][1]["type"]
        key = "events[1].type"
    return to_toml(d), key


@st.composite
def whole_table_wrong(draw):
    d = _copy()
    name = draw(st.sampled_from([*TABLES, "events", "obstacles"]))
    d[name] = draw(st.sampled_from([3, "x", [1, 2]] if name in TABLES else [3, "x", {"a": 1}]))
    return to_toml(d), name


@st.composite
def not_toml(draw):
    text = draw(
        st.sampled_from(
            [
                "name = \n",
                "[[events]\ntype = 'x'\n",
                '{"name": "json, not toml"}\n',
                to_toml(BASE)[:-40] + "\n[sim\n",
                "seed = 1\nseed = 2\n",
                "duration_s = 1.0.0\n",
                to_toml(BASE) + "\n[sim]\ntimestep_s = 0.01\n",  # a table defined twice
            ]
        )
    )
    return text, None


@st.composite
def not_utf8(draw):
    return draw(st.sampled_from([b"\xff\xfe\x00n\x00a", b"name = '\xe9t\xe9'\n"])), None


BROKEN = st.one_of(
    wrong_type(),
    not_finite(),
    out_of_range(),
    bad_choice(),
    unknown_key(),
    events_out_of_order(),
    event_after_the_end(),
    missing_cable(),
    cross_field(),
    whole_table_wrong(),
    not_toml(),
    not_utf8(),
)


def _check_refusal(cli, argv: list[str], path: Path, key: str | None) -> None:
    p = cli(*argv)
    assert p.code == 2, (argv, p.err, p.out)
    assert len(p.err_lines) == 1, p.err
    assert "Traceback" not in p.err
    assert str(path) in p.err_lines[0], p.err_lines[0]
    if key is not None:
        assert f": {key}" in p.err_lines[0], (key, p.err_lines[0])
    assert p.out == ""


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(BROKEN)
def test_broken_scenario_is_refused_with_one_line(cli, broken):
    content, key = broken
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "broken.toml"
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        _check_refusal(cli, ["check", str(path)], path, key)
        out = Path(tmp) / "out"
        _check_refusal(cli, ["run", str(path), "--out", str(out)], path, key)
        assert not out.exists()  # no half-written output
        assert sorted(p.name for p in Path(tmp).iterdir()) == ["broken.toml"]


@settings(max_examples=300, deadline=None, derandomize=True)
@given(BROKEN)
def test_every_generated_file_is_invalid_and_names_its_key(broken):
    # the loader alone, on many more examples than the command-line test above can afford
    content, key = broken
    try:
        text = content.decode("utf-8") if isinstance(content, bytes) else content
        data = tomllib.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        assert key is None
        return
    try:
        config.parse_scenario(data, "x.toml")
    except config.ScenarioError as exc:
        assert key is None or exc.key == key or exc.key.startswith(key + "["), (key, str(exc))
    else:
        raise AssertionError(f"a valid file was generated (expected an error at {key}):\n{text}")
