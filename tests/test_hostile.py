"""Inputs from a hostile or careless user: each is refused with one line and exit status 2 (or, where it
is valid, handled), and nothing already written is lost.

The project's rule for bad input: one line on stderr naming the file, the key and what was expected,
exit status 2, no traceback, no output made. Hypothesis covers the wide input spaces (scenario strings
and numbers); the rest are the specific failures found, one test each.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from uuvtransport import cli
from uuvtransport.cli import main
from uuvtransport.config import schema
from uuvtransport.config.schema import ScenarioError, parse_scenario, scenario_to_toml

REPO = Path(__file__).resolve().parents[1]


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], *expect: str) -> str:
    """Run the command line in this process; check exit 2 and one line on stderr holding `expect`."""
    rc = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for e in expect:
        assert e in lines[0], (e, lines[0])
    return lines[0]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.sim.loop import run

    out = tmp_path_factory.mktemp("hostile_run")
    run(load_scenario("single_lift"), out, duration=1.0, progress=False)
    return out / "run.mcap"


# ---------------------------------------------------------------- 1. values that overflow the planner


def test_box_exponents_of_300_are_refused(tmp_path, capsys):
    # every command was NaN: |Δ/a|^600 overflows float64 a few metres from the box
    f = _write(
        tmp_path / "e300.toml",
        '[[obstacles]]\nname = "b"\nshape = "box"\ncenter_m = [20.0, 20.0, 0.0]\n'
        "exponents = [300.0, 300.0, 300.0]\n",
    )
    _refused(capsys, ["check", str(f)], str(f), "obstacles[0].exponents[0]", "≤ 10")


# the documented limits (test_limits_are_on_the_reference_page checks the schema holds these)
_LIM, _SPEED = 1e5, 10.0
_EXP, _SIZE = (0.1, 10.0), (0.01, 1e4)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    e=st.one_of(st.sampled_from(_EXP), st.floats(*_EXP)),
    a=st.one_of(st.sampled_from(_SIZE), st.floats(*_SIZE)),
    corner=st.sampled_from([-1.0, 1.0]),
    moving=st.booleans(),
)
def test_guidance_stays_finite_anywhere_within_the_limits(e, a, corner, moving):
    """The farthest waypoint from the smallest obstacle, at the largest exponent the schema allows
    (and a linear obstacle at the largest speed after the longest run): every reference is finite."""
    from uuvtransport.sim.build import make_planner as Guidance  # a scenario -> its Guidance

    start = [corner * _LIM] * 3
    obstacle: dict[str, Any] = {
        "name": "b",
        "shape": "custom",
        "center_m": [-corner * _LIM] * 3,
        "size_m": [a, a, a],
        "exponents": [e, e, e],
    }
    t0 = 0.0
    if moving:
        obstacle |= {"motion": "linear", "velocity_m_s": [-corner * _SPEED] * 3}
        t0 = 1e6  # the longest run: the obstacle is 1e7 m out
    data = {
        "duration_s": 1e6,
        "formation": {"side_m": 0.2, "scale_min": 0.05},
        "cable": {"length_m": 0.5, "axial_stiffness_n": 5e3},  # a short cable: softer, for the shipped dt
        "planner": {
            "margin_m": 0.0,
            "start_m": start,
            "goal_m": [start[0], start[1] - corner * 10, start[2]],
        },
        "obstacles": [obstacle],
    }
    g = Guidance(parse_scenario(data, "limits.toml"))
    for k in range(3):
        ref = g(t0 + 0.05 * k, 0.05, g.p)
        for v in (ref.waypoint, ref.waypoint_vel, ref.d, ref.d_dot, ref.shape, np.asarray(ref.scale)):
            assert np.all(np.isfinite(v)), (e, a, corner, moving, ref)


_ANY = st.floats(allow_nan=False, allow_infinity=False, width=64)


def _log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda x: 10.0**x)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    size=st.lists(_log_uniform(1e-3, 2e4), min_size=3, max_size=3),
    exps=st.lists(_log_uniform(0.02, 30.0), min_size=3, max_size=3),
    centre=st.lists(st.floats(-1.3e5, 1.3e5), min_size=3, max_size=3),
    wild=st.one_of(st.none(), st.tuples(st.integers(0, 8), _ANY)),
)
def test_an_accepted_obstacle_builds_in_mujoco_and_plans_finite(size, exps, centre, wild):
    """Any numbers (around the limits, and one of them anything at all): the validator refuses them
    naming the key, or MuJoCo meshes the obstacle, the first step runs and the guidance's first
    references are finite."""
    if wild is not None:
        [size, exps, centre][wild[0] // 3][wild[0] % 3] = wild[1]
    import mujoco

    from uuvtransport.model.scene import build_scene
    from uuvtransport.sim.build import initial_state
    from uuvtransport.sim.build import make_planner as Guidance  # a scenario -> its Guidance

    ob = {"name": "b", "shape": "custom", "size_m": size, "exponents": exps, "center_m": centre}
    try:
        sc = parse_scenario({"obstacles": [ob], "planner": {"goal_m": [0.0, 0.0, 40.0]}}, "n.toml")
    except ScenarioError as exc:
        assert exc.key.startswith("obstacles[0]."), exc
        event("refused")
        return
    try:
        g = Guidance(sc)
    except ValueError as exc:  # PlanningError: the start or the goal inside it is a clean refusal too
        assert "inside obstacle" in str(exc)
        event("start or goal inside")
        return
    event("accepted")
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(0)))
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.model.key("start").id)
    mujoco.mj_step(scene.model, data)
    for k in range(3):
        ref = g(0.05 * k, 0.05, g.p)
        assert np.all(np.isfinite(ref.waypoint)) and np.all(np.isfinite(ref.shape)), (size, exps, centre)


# ------------------------------------------------------------------- 2. strings: refused or round-trip


def _with_strings(text: str) -> dict[str, Any]:
    return {
        "name": text,
        "description": text,
        "obstacles": [{"name": text or "x", "shape": "sphere", "center_m": [20.0, 20.0, 0.0]}],
    }


@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=30))
def test_every_accepted_string_round_trips_through_the_scenario_toml(text):
    """The run log stores `scenario_to_toml(sc)`; plot, replay and render read it back. A string the
    validator accepts must come back the same; one it cannot hold (a control character) is refused."""
    has_control = any(ord(c) < 0x20 or 0x7F <= ord(c) <= 0x9F for c in text)
    try:
        sc = parse_scenario(_with_strings(text), "s.toml")
    except ScenarioError as exc:
        assert has_control, exc
        assert "control characters" in str(exc) and "\n" not in str(exc)
        return
    assert not has_control, repr(text)
    back = parse_scenario(tomllib.loads(scenario_to_toml(sc)), "s.toml")
    assert back == sc


def test_newline_in_a_name_is_refused(tmp_path, capsys):
    f = _write(tmp_path / "nl.toml", 'name = "two\\nlines"\n')
    _refused(capsys, ["check", str(f)], "nl.toml", "name", "control characters")


# ---------------------------------------------------------------------------------- 3. coordinates


@pytest.mark.parametrize(
    "table, key",
    [
        ("[planner]\nstart_m = [1e10, 1e10, 0.0]\n", "planner.start_m[0]"),
        ("[planner]\ngoal_m = [0.0, -2e5, 0.0]\n", "planner.goal_m[1]"),
        ('[[obstacles]]\nname = "o"\ncenter_m = [0.0, 0.0, 1e6]\n', "obstacles[0].center_m[2]"),
        (
            '[[obstacles]]\nname = "o"\nmotion = "circular"\nangular_rate_rad_s = 0.1\n'
            "center_m = [20.0, 20.0, 0.0]\norbit_center_m = [1e9, 0.0, 0.0]\n",
            "obstacles[0].orbit_center_m[0]",
        ),
        (
            '[[obstacles]]\nname = "o"\nmotion = "path"\npath_times_s = [0.0, 1.0]\n'
            "path_points_m = [[20.0, 20.0, 0.0], [1e12, 20.0, 0.0]]\n",
            "obstacles[0].path_points_m[1][0]",
        ),
    ],
)
def test_coordinates_beyond_the_limit_are_refused(tmp_path, capsys, table, key):
    # near 1e10 m MuJoCo reset the simulation at t = 0 (mjMAXVAL); the limit is 1e5 m
    f = _write(tmp_path / "far.toml", table)
    _refused(capsys, ["check", str(f)], "far.toml", key, "100000")


# ----------------------------------------------------------- 4. inputs that exhaust memory or never end


def test_more_obstacles_than_mujoco_can_hold_are_refused():
    obs = [
        {"name": f"o{i}", "center_m": [200.0 + 3 * (i % 100), 200.0 + 3 * (i // 100), 0.0]}
        for i in range(1001)
    ]
    with pytest.raises(ScenarioError, match=r"obstacles: expected at most 1000 obstacles"):
        parse_scenario({"obstacles": obs}, "many.toml")
    assert len(parse_scenario({"obstacles": obs[:1000]}, "many.toml").obstacles) == 1000


@pytest.mark.parametrize("value", ["1e7", "inf", "nan", "0", "-5"])
def test_duration_flag_has_the_files_range(tmp_path, capsys, value):
    out = tmp_path / "out"
    _refused(capsys, ["run", "single_lift", "--duration", value, "--out", str(out)], "--duration")
    assert not out.exists()


@pytest.mark.parametrize("value", ["-1", str(2**32), str(10**30)])
def test_seed_flag_has_the_files_range(tmp_path, capsys, value):
    out = tmp_path / "out"
    _refused(capsys, ["run", "single_lift", "--seed", value, "--out", str(out)], "--seed")
    assert not out.exists()


def test_plan_of_a_far_goal_is_bounded(tmp_path, capsys, monkeypatch):
    # the offline plan keeps every waypoint: a far goal over a long duration grew ~60 MiB/s
    monkeypatch.setattr(cli, "MAX_PLAN_STEPS", 400)
    f = _write(tmp_path / "far.toml", "duration_s = 1e6\n[planner]\ngoal_m = [1e5, 1e5, 0.0]\n")
    png = tmp_path / "plan.png"
    _refused(capsys, ["plan", str(f), "-o", str(png)], "far.toml", "duration_s", "at most 400 waypoints")
    assert not png.exists()


@pytest.mark.parametrize("fps", ["1e7", "inf", "nan", "0.5", "0"])
def test_render_fps_out_of_range_is_refused(tmp_path, capsys, mcap, fps):
    mp4 = tmp_path / "v.mp4"
    _refused(capsys, ["render", str(mcap), "-o", str(mp4), "--fps", fps], "--fps", "[1, 240]")
    assert not mp4.exists()


def test_scenario_files_that_are_not_small_regular_files_are_refused(tmp_path, capsys):
    big = _write(tmp_path / "big.toml", "# " + "x" * (schema.MAX_FILE_BYTES + 10) + "\nseed = 1\n")
    _refused(capsys, ["check", str(big)], "big.toml", f"at most {schema.MAX_FILE_BYTES} bytes")
    _refused(capsys, ["check", "/dev/zero"], "/dev/zero", "regular file")
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)  # opening it would block for ever
    _refused(capsys, ["check", str(fifo)], "pipe.toml", "regular file")
    _refused(capsys, ["check", str(tmp_path)], "regular file")


# ------------------------------------------------------------------ 5. one line and exit 2, not a crash


def test_deeply_nested_toml_is_refused(tmp_path, capsys):
    f = _write(tmp_path / "deep.toml", "a = " + "[" * 5000 + "]" * 5000 + "\n")
    _refused(capsys, ["check", str(f)], "deep.toml", "nested")


@pytest.mark.parametrize(
    "body, key",
    [
        ('shape = "box"\nsize_m = [1e-6, 1e-6, 1e-6]\n', "obstacles[0].size_m[0]"),  # "mesh volume too small"
        ('shape = "custom"\nexponents = [1e-6, 1e-6, 1e-6]\n', "obstacles[0].exponents[0]"),  # coplanar hull
    ],
)
def test_obstacles_mujoco_cannot_mesh_are_refused(tmp_path, capsys, body, key):
    f = _write(tmp_path / "mesh.toml", f'[[obstacles]]\nname = "b"\ncenter_m = [20.0, 20.0, 0.0]\n{body}')
    out = tmp_path / "out"
    _refused(capsys, ["run", str(f), "--out", str(out)], "mesh.toml", key)
    assert not out.exists()


def test_names_differing_after_a_nul_are_refused(tmp_path, capsys):
    # MuJoCo's names are C strings: "a\0b" and "a\0c" were both "a"
    f = _write(
        tmp_path / "nul.toml",
        '[[obstacles]]\nname = "a\\u0000b"\ncenter_m = [20.0, 20.0, 0.0]\n'
        '[[obstacles]]\nname = "a\\u0000c"\ncenter_m = [20.0, -20.0, 0.0]\n',
    )
    _refused(capsys, ["check", str(f)], "nul.toml", "obstacles[0].name", "control characters")


def test_output_paths_that_are_not_usable_are_refused(tmp_path, capsys):
    a_file = _write(tmp_path / "a_file", "precious\n")
    for bad in (str(a_file), str(a_file / "below"), "/dev/null", ""):
        _refused(capsys, ["run", "single_lift", "--out", bad, "--duration", "0.1"], "--out")
    for bad in (str(tmp_path), str(a_file / "below.xml"), "/dev/null", ""):
        _refused(capsys, ["export-model", "single_lift", "-o", bad], "--output")
    assert a_file.read_text() == "precious\n"  # nothing already written is lost


def _mislabel(src: Path, dst: Path, topic: str = "/uuvtransport/cables") -> None:
    """A copy of a run log whose `topic` messages are bytes that do not decode as its schema."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as g:
        r = make_reader(f)
        w = Writer(g)
        w.start()
        summary = r.get_summary()
        assert summary is not None
        sids = {i: w.register_schema(s.name, s.encoding, s.data) for i, s in summary.schemas.items()}
        cids = {
            i: w.register_channel(c.topic, c.message_encoding, sids[c.schema_id])
            for i, c in summary.channels.items()
        }
        for m in r.iter_metadata():
            w.add_metadata(m.name, m.metadata)
        for _, ch, msg in r.iter_messages():
            data = b"\xff\xff\xff\xff" if ch.topic == topic else msg.data
            w.add_message(cids[ch.id], msg.log_time, data, msg.publish_time)
        w.finish()


@pytest.mark.parametrize("command", ["plot", "render", "replay"])
def test_a_mislabelled_log_channel_is_one_line_naming_the_path_once(tmp_path, capsys, mcap, command):
    bad = tmp_path / "bad.mcap"
    _mislabel(mcap, bad)
    argv = {
        "plot": ["plot", str(bad), "-o", str(tmp_path / "figs")],
        "render": ["render", str(bad), "-o", str(tmp_path / "v.mp4")],
        "replay": ["replay", str(bad), "--save", str(tmp_path / "r.rrd")],
    }[command]
    line = _refused(capsys, argv, "/uuvtransport/cables", "Cables")
    assert line.count(str(bad)) == 1, line


def test_regression_json_at_a_folder_is_refused_before_running(tmp_path, capsys):
    from uuvtransport.regression.suite import main as regression_main

    rc = regression_main(["--json", str(tmp_path), "snatch_single"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--json" in err[0], err


# ------------------------------------------------------------------------- 6. check = run's pre-flight


@pytest.mark.parametrize("where", ["start", "goal"])
def test_check_refuses_a_start_or_goal_inside_an_obstacle(tmp_path, capsys, where):
    centre = [0.0, 0.0, 0.0] if where == "start" else [50.0, 50.0, 30.0]
    f = _write(
        tmp_path / "inside.toml",
        f'[[obstacles]]\nname = "rock"\nshape = "sphere"\ncenter_m = {centre}\nsize_m = [3.0, 3.0, 3.0]\n',
    )
    _refused(capsys, ["check", str(f)], "inside.toml", "planner", where, "rock")


# -------------------------------------------------------------------------------------- 7. regression


def test_update_bounds_refuses_an_installed_package(tmp_path, capsys, monkeypatch):
    from uuvtransport.regression import suite

    installed = tmp_path / "lib" / "python3" / "site-packages" / "uuvtransport" / "scenarios" / "regression"
    installed.mkdir(parents=True)
    monkeypatch.setattr(suite, "cases_dir", lambda: installed)
    rc = suite.main(["--update-bounds", "--json", str(tmp_path / "r.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "installed package" in err[0], err


@pytest.mark.slow  # two hour-long cases; the default suite's test_signals stops regression's workers too
def test_ctrl_c_during_regression_is_one_line_and_exit_130(tmp_path):
    # two cases long enough (an hour simulated) that Ctrl-C surely lands while both workers run
    cases = tmp_path / "cases"
    cases.mkdir()
    text = (REPO / "scenarios" / "regression" / "snatch_single.toml").read_text()
    for name in ("long_a", "long_b"):
        (cases / f"{name}.toml").write_text(text.replace("duration_s = 25.0", "duration_s = 3600.0"))
    # the real command line, with the suite's folder pointed at these cases
    wrapper = (
        "import sys; from pathlib import Path; from uuvtransport.regression import suite; "
        "suite.cases_dir = lambda: Path(sys.argv[1]); sys.exit(suite.main(sys.argv[2:]))"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", wrapper, str(cases), "-j", "2", "--json", str(tmp_path / "r.json")]
        + ["--out", str(tmp_path / "runs"), "long_a", "long_b"],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        start_new_session=True,  # its own process group, as a terminal's Ctrl-C reaches it
    )
    # wait until both workers have started a case (their run folders appear), then Ctrl-C the group
    for _ in range(1200):
        if proc.poll() is not None or len(list((tmp_path / "runs").glob("long_*"))) == 2:
            break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert proc.returncode == 130, err
    assert lines == ["uuvtransport regression: interrupted"], err


# ------------------------------------------------------------------------------------------ 8. replay


def test_replay_without_a_display_suggests_save(capsys, mcap, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    _refused(capsys, ["replay", str(mcap)], "--save")


def test_a_failed_replay_leaves_no_partial_rrd(tmp_path, mcap, monkeypatch):
    from uuvtransport.viz import replay as replay_mod

    old = _write(tmp_path / "run.rrd", "an older recording\n")

    def boom(*_: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(replay_mod, "_log_plots", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        replay_mod.replay(mcap, save=old)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]
    assert old.read_text() == "an older recording\n"


# ----------------------------------------------------------------------------------- 9. error lines


def test_a_duplicate_key_is_named(tmp_path, capsys):
    f = _write(tmp_path / "dup.toml", "[planner]\nspeed_m_s = 0.4\nmargin_m = 0.5\nspeed_m_s = 0.5\n")
    _refused(capsys, ["check", str(f)], "dup.toml", "planner.speed_m_s", "once")
    f = _write(tmp_path / "dup2.toml", '[[obstacles]]\nname = "a"\nname = "b"\n')
    _refused(capsys, ["check", str(f)], "dup2.toml", "obstacles.name", "once")


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    spot=st.sampled_from(["seed", "name", "duration_s", "sim.timestep_s", "planner.goal_m"]),
    size=st.integers(200, 20_000),
)
def test_a_huge_bad_value_is_cut_in_the_message(tmp_path, capsys, spot, size):
    bad = {
        "seed": "9" * min(size, 4000),  # an integer too big for any field (tomllib reads up to 4300 digits)
        "name": f"[{'1, ' * size}1]",  # an array where a string goes
        "duration_s": f'"{"x" * size}"',  # a string where a number goes
        "sim.timestep_s": "[" + ", ".join(["1.0"] * size) + "]",
        "planner.goal_m": "[" + ", ".join(["1.0"] * size) + "]",
    }[spot]
    table, _, key = spot.rpartition(".")
    text = (f"[{table}]\n" if table else "") + f"{key} = {bad}\n"
    f = _write(tmp_path / "huge.toml", text)
    line = _refused(capsys, ["check", str(f)], "huge.toml", spot)
    assert len(line) < 200 + len(str(f)), line


def test_control_characters_in_an_unknown_key_stay_on_one_line(tmp_path, capsys):
    f = _write(tmp_path / "key.toml", '"a\\nb" = 1\n')
    _refused(capsys, ["check", str(f)], "key.toml", "unknown key")


def test_check_is_still_ok_on_the_shipped_scenarios(capsys):
    assert main(["check", "single_lift", "dynamic_obstacles", "regression/snatch_double"]) == 0
    assert capsys.readouterr().out.count(": ok (") == 3


def test_limits_are_on_the_reference_page():
    assert (schema.COORD_LIMIT_M, schema.SPEED_LIMIT_M_S) == (_LIM, _SPEED)
    assert (schema.EXPONENT_MIN, schema.EXPONENT_MAX) == _EXP
    assert (schema.SIZE_MIN_M, schema.SIZE_MAX_M) == _SIZE
    page = (REPO / "docs" / "scenario-reference.md").read_text()
    assert page == schema.reference_markdown() + "\n"
    for text in ("≤ 100000 m", "0.1 to 10", f"at most {schema.MAX_OBSTACLES} obstacles", "mjMAXVAL"):
        assert text in page
