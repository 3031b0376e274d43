"""The run loop, its outputs (run.mcap, summary.json) and the command line."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from uuvtransport.config.schema import SimConfig, load_scenario, parse_scenario
from uuvtransport.io.log import read_run
from uuvtransport.sim.loop import STATUSES, run

CONTRACT_TOPICS = {
    "/tf",
    "/uuvtransport/state",
    "/uuvtransport/cables",
    "/uuvtransport/obstacles",
    "/uuvtransport/formation",
    "/uuvtransport/control",
    "/uuvtransport/events",
    "/uuvtransport/scene",  # an extension: foxglove.SceneUpdate with the bodies' shapes, for Foxglove
}
SUMMARY_KEYS = {
    "status",
    "sim_time_s",
    "wall_time_s",
    "steps",
    "settling_time_s",
    "max_abs_edge_error_after_settling_m",
    "rms_edge_error_m",
    "final_goal_distance_m",
    "min_obstacle_clearance_m",
    "collisions",
    "max_cable_tension_n",
    "slack_events",
    "max_payload_swing_deg",
    "control_effort",
}


def _read(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = [(ch.topic, msg.log_time, proto) for _, ch, msg, proto in reader.iter_decoded_messages()]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    return msgs, meta, summary


def test_run_writes_summary_with_contract_fields(short_run):
    r = short_run("single_lift", duration=4.0)
    sc, result, out = r.scenario, r.result, r.out
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= s.keys()
    assert s["status"] in STATUSES
    assert s["sim_time_s"] == pytest.approx(4.0, abs=sc.sim.timestep_s * sc.substeps)
    assert s["steps"] == round(s["sim_time_s"] / sc.sim.timestep_s)
    assert s == json.loads(json.dumps(result.summary, default=float))
    assert not list(out.glob(".*partial"))  # the temporary file was renamed


def test_mcap_decodes_with_standard_readers(short_run):
    r = short_run("single_lift", duration=4.0)
    sc, out = r.scenario, r.out
    msgs, meta, summary = _read(out / "run.mcap")
    topics = {t for t, _, _ in msgs}
    assert topics == CONTRACT_TOPICS
    assert {"run", "scenario", "summary"} <= meta.keys()
    assert meta["run"]["seed"] == str(sc.seed)
    assert json.loads(meta["summary"]["json"])["status"] in STATUSES
    reparsed = parse_scenario(__import__("tomllib").loads(meta["scenario"]["toml"]), "logged.toml")
    assert reparsed.obstacles == sc.obstacles and reparsed.planner == sc.planner
    # every channel carries its schema
    assert all(summary.schemas[ch.schema_id].data for ch in summary.channels.values())
    n_log = sum(1 for t, _, _ in msgs if t == "/uuvtransport/state")
    assert n_log == pytest.approx(4.0 * sc.sim.log_rate_hz, abs=1)
    state = next(p for t, _, p in msgs if t == "/uuvtransport/state")
    assert len(state.hand) == 4 and len(state.body) == 4
    assert {"x", "y", "z"} <= {f.name for f in state.payload.DESCRIPTOR.fields}
    tf = next(p for t, _, p in msgs if t == "/tf")
    assert [tr.child_frame_id for tr in tf.transforms] == [
        "uuv_1",
        "uuv_2",
        "uuv_3",
        "uuv_4",
        "payload",
        "waypoint",
    ]
    cables = [p for t, _, p in msgs if t == "/uuvtransport/cables"]
    assert all(len(c.tension) == 4 and min(c.tension) >= 0 for c in cables)
    scene = [p for t, _, p in msgs if t == "/uuvtransport/scene"]
    ids = {e.id for e in scene[0].entities}
    assert {"uuv_1", "uuv_4", "payload"} <= ids and {f"obstacle/{o.name}" for o in sc.obstacles} <= ids
    assert all(len(p.entities[0].lines[0].points) == 8 for p in scene[1:])  # the four cables each log tick
    obstacles = next(p for t, _, p in msgs if t == "/uuvtransport/obstacles")
    assert [o.name for o in obstacles.obstacles] == [o.name for o in sc.obstacles]
    times = [lt for t, lt, _ in msgs if t == "/uuvtransport/state"]
    assert times == sorted(times) and times[0] == 0  # log time is simulation time, ns


def _xyz(vs) -> list[list[float]]:
    return [[v.x, v.y, v.z] for v in vs]


def test_log_messages_decode_to_the_values_of_their_own_call(tmp_path):
    """`RunLog` fills one template per layout in place: each message decodes (standard decoder) to the
    values of its own call and nothing of an earlier one, across ticks that change every value (zeros
    included), a controller without the optional fields after one with them (and one without Ŵ only),
    and a change of edge set."""
    from uuvtransport.io.log import RunLog

    rng = np.random.default_rng(4)
    frames = ["uuv_1", "uuv_2", "uuv_3", "uuv_4", "payload", "waypoint"]
    path = tmp_path / "t.mcap"
    calls: list[tuple[str, float, dict]] = []
    with RunLog(path, {}, "", frames) as log:
        for i in range(6):
            t = 0.2 * i
            zero = i == 3  # all-zero values: proto3 leaves them out
            r = (lambda *shape: np.zeros(shape)) if zero else (lambda *shape: rng.normal(size=shape))
            phi = None if i == 4 else r(4, 12)
            w = None if phi is None or i == 5 else r(4)
            edges = np.array([[0, 1], [1, 2], [0, 4]]) if i < 2 else np.array([[0, 1], [0, 4]])
            tick = {
                "tf": dict(pos=r(6, 3), quat=r(6, 4)),
                "control": dict(
                    tau_bar=r(4, 3), tau_hand=r(4, 3), phi_hat=phi, w_hat_norm=w,
                    disturbance_estimate=None if phi is None else r(4, 3), disturbance_true=r(4, 3),
                ),
                "scene_cables": dict(tow=r(4, 3), hook=r(4, 3), rgba=np.abs(r(4, 4))),
                "cables": dict(
                    tension=np.abs(r(4)), length=r(4), taut=r(4) > 0, broken=r(4) > 1.0, rest_length=r(4)
                ),
                "state": dict(
                    hand=r(4, 3), body=r(4, 3), payload=r(3), payload_velocity=r(3), waypoint=r(3),
                    waypoint_velocity=r(3), hand_velocity=r(4, 3), pitch=r(4), heading=r(4), roll=r(4),
                    payload_swing_deg=float(r(1)[0]), current=r(3),
                ),
                "formation": dict(
                    edges=edges, desired=r(len(edges)), actual=r(len(edges)), scale=float(r(1)[0])
                ),
            }  # fmt: skip
            for name, kw in tick.items():
                getattr(log, name)(t, **kw)
                calls.append((name, t, kw))
    msgs, _, _ = _read(path)
    assert len(msgs) == len(calls)
    topic = {"tf": "/tf", "scene_cables": "/uuvtransport/scene"}
    for (name, t, kw), (top, log_time, m) in zip(calls, msgs, strict=True):
        assert top == topic.get(name, f"/uuvtransport/{name}") and log_time == round(t * 1e9)
        if name == "tf":
            assert [tr.child_frame_id for tr in m.transforms] == frames
            assert [tr.timestamp.ToNanoseconds() for tr in m.transforms] == [log_time] * 6
            assert [[tr.translation.x, tr.translation.y, tr.translation.z] for tr in m.transforms] == kw[
                "pos"
            ].tolist()
            assert [[q.w, q.x, q.y, q.z] for q in (tr.rotation for tr in m.transforms)] == kw["quat"].tolist()
        elif name == "scene_cables":
            line = m.entities[0].lines[0]
            assert m.entities[0].timestamp.ToNanoseconds() == log_time
            ends = np.stack([kw["tow"], kw["hook"]], axis=1).reshape(8, 3)
            assert _xyz(line.points) == ends.tolist()
            assert [[c.r, c.g, c.b, c.a] for c in line.colors] == np.repeat(kw["rgba"], 2, axis=0).tolist()
        elif name == "formation":
            assert [[e.i, e.j] for e in m.edges] == kw["edges"].tolist()
            assert list(m.desired) == kw["desired"].tolist() and list(m.actual) == kw["actual"].tolist()
            assert list(m.error) == (kw["actual"] - kw["desired"]).tolist() and m.scale == kw["scale"]
        else:
            assert m.t == t
            for field, want in kw.items():
                got = getattr(m, field)
                if want is None:  # left out
                    assert len(got) == 0, (name, field)
                elif field == "phi_hat":
                    assert [list(v.values) for v in got] == want.tolist()
                elif isinstance(want, float):
                    assert got == want, (name, field)
                elif want.ndim == 2:
                    assert _xyz(got) == want.tolist(), (name, field)
                elif hasattr(got, "x"):
                    assert [got.x, got.y, got.z] == want.tolist(), (name, field)
                else:
                    assert list(got) == want.tolist(), (name, field)


def test_same_seed_same_log(tmp_path, short_run):
    a = short_run("single_lift", duration=2.0)  # shared: made in another folder, perhaps by another test
    sc = a.scenario
    b = run(sc, tmp_path / "b", duration=2.0, progress=False, seed=a.seed)
    ma, _, _ = _read(a.mcap)
    mb, _, _ = _read(b.mcap_path)
    assert [(t, lt, p.SerializeToString()) for t, lt, p in ma] == [
        (t, lt, p.SerializeToString()) for t, lt, p in mb
    ]
    c = run(sc, tmp_path / "c", duration=2.0, progress=False, seed=a.seed + 1)
    mc, _, _ = _read(c.mcap_path)
    assert [p.SerializeToString() for t, _, p in ma if t == "/tf"] != [
        p.SerializeToString() for t, _, p in mc if t == "/tf"
    ]


def test_chosen_timestep_agrees_with_a_four_times_smaller_one():
    """Close means, under the paper's controller: every body within 5 mm over 10 s, mean tension within 1 %.

    Snatch peaks (a cable going taut after slack) depend on the constraint's softness relative to the
    step and are not part of this claim (mujoco-notes.md: they scale with solref).
    """

    def trajectory(dt: float):
        sc = parse_scenario({"sim": {"timestep_s": dt}}, "dt.toml")
        pos, ten = [], []

        def on_tick(t, m, d):
            pos.append(d.xpos[1:].copy())
            ten.append(d.sensordata[:4].copy())

        run(sc, None, duration=10.0, progress=False, on_tick=on_tick)
        return np.array(pos), np.array(ten)

    dt = SimConfig().timestep_s  # the default
    pa, ta = trajectory(dt)
    pb, tb = trajectory(dt / 4.0)
    assert np.abs(pa - pb).max() < 0.005
    assert ta.mean() == pytest.approx(tb.mean(), rel=0.01)


def test_divergence_is_detected_and_logged(tmp_path):
    sc = load_scenario("single_lift")

    def blow_up(t, m, d):
        if t > 1.0:
            d.qvel[0] = 1e6

    r = run(sc, tmp_path, duration=3.0, progress=False, on_tick=blow_up)
    assert r.summary["status"] == "diverged"
    assert "divergence" in r.summary["reason"]
    msgs, meta, _ = _read(r.mcap_path)
    assert json.loads(meta["summary"]["json"])["status"] == "diverged"
    assert any(t == "/uuvtransport/events" and "diverged" in p.message for t, _, p in msgs)


def test_interrupt_leaves_a_valid_log(tmp_path):
    sc = load_scenario("single_lift")

    def interrupt(t, m, d):
        if t > 1.5:
            raise KeyboardInterrupt

    r = run(sc, tmp_path, duration=5.0, progress=False, on_tick=interrupt)
    assert r.summary["status"] == "interrupted"
    msgs, meta, _ = _read(tmp_path / "run.mcap")
    assert json.loads(meta["summary"]["json"])["status"] == "interrupted"
    assert max(lt for _, lt, _ in msgs) >= 1.4e9


@pytest.mark.parametrize(
    ("content", "key"),
    [
        ("this is not toml [", "expected valid TOML"),
        ("duration_s = 'long'", "duration_s"),
        ("duration_s = nan", "duration_s"),
        ("[sim]\ntimestep_s = inf", "sim.timestep_s"),
        ("[sim]\ncontrol_rate_hz = 33.0", "sim.control_rate_hz"),
        ("[cable]\nlength_m = -1.0", "cable.length_m"),
        ("[payload]\nvariant = 'triple'", "payload.variant"),
        ("[planner]\ngoal = [1, 2, 3]", "planner.goal"),
        ("[water]\ncurrent_m_s = [1.0, 2.0]", "water.current_m_s"),
        ("[[obstacles]]\nname = 'a'\nshape = 'sphere'\nsize_m = [1.0, 2.0, 1.0]", "obstacles[0]"),
        ("[[obstacles]]\nname = 'a'\nshape = 'custom'", "obstacles[0].exponents"),
        ("unknown = 1", "unknown"),
    ],
)
def test_bad_scenario_is_refused_cleanly(tmp_path, cli, content, key):
    bad = tmp_path / "bad.toml"
    bad.write_text(content)
    out = tmp_path / "out"
    for cmd in (
        ["check", bad],
        ["run", bad, "--out", out],
        ["export-model", bad, "-o", out / "x.xml"],
    ):
        p = cli(*cmd, cwd=tmp_path)
        assert p.code == 2, p.err
        assert len(p.err_lines) == 1, p.err
        assert str(bad) in p.err_lines[0] and key in p.err_lines[0]
        assert "Traceback" not in p.err and p.out == ""
    assert not out.exists()


def test_missing_file_and_bad_arguments(tmp_path, cli):
    p = cli("run", tmp_path / "nope.toml", cwd=tmp_path)
    assert p.code == 2 and "nope.toml" in p.err and len(p.err_lines) == 1
    p = cli("run", "--duration", "-3", cwd=tmp_path)
    assert p.code == 2 and "--duration" in p.err and len(p.err_lines) == 1
    p = cli("frobnicate", cwd=tmp_path)
    assert p.code == 2 and len(p.err_lines) == 1 and p.err_lines[0].startswith("uuvtransport: error: ")
    assert not (tmp_path / "runs").exists()


def test_console_script_exit_status_and_one_line_error(tmp_path):
    """The one spawned command line (the rest call `main` in-process): `python -m uuvtransport.cli`,
    from a folder outside the repository, checks a shipped scenario and refuses a broken file with
    exit status 2 and one line on stderr."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[cable]\nlength_m = -1.0")
    p = subprocess.run(
        [sys.executable, "-m", "uuvtransport.cli", "check", "single_lift", str(bad)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONWARNINGS="ignore"),
        timeout=300,
    )
    assert p.returncode == 2, p.stderr
    assert p.stdout.startswith("single_lift: ok")
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uuvtransport: error: ") and "Traceback" not in p.stderr
    assert str(bad) in lines[0] and "cable.length_m" in lines[0]


def test_bad_input_keeps_earlier_outputs(tmp_path, cli):
    out = tmp_path / "out"
    assert cli("run", "single_lift", "--out", out, "--duration", "0.5").code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = -1")
    assert cli("run", bad, "--out", out).code == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_cli_run_check_and_export_from_any_folder(tmp_path, cli):
    p = cli("run", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert p.code == 0, p.err
    assert (tmp_path / "o" / "run.mcap").exists() and (tmp_path / "o" / "summary.json").exists()
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    rows = dict(re.split(r"\s{2,}", ln.strip(), maxsplit=1) for ln in p.out.splitlines())
    assert rows["status"] == s["status"] and rows["sim time"] == f"{s['sim_time_s']:.1f} s"
    assert read_run(tmp_path / "o" / "run.mcap").metadata["run"]["command_line"] == (
        "uuvtransport run --out o --duration 1"
    )
    p = cli("check", "single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles", cwd=tmp_path)
    assert p.code == 0, p.err
    assert [ln.split(":")[0] for ln in p.out.splitlines()] == [
        "single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"
    ]  # fmt: skip
    p = cli("export-model", "dense_disturbance", "-o", "scene.xml", cwd=tmp_path)
    assert p.code == 0, p.err
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    assert model.ntendon == 4 and model.ngravcomp >= 5 and model.nkey == 1
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=200)
    assert all(w.number == 0 for w in data.warning)


def test_rerun_checker_reports_every_topic_ok(short_run):
    import shutil

    exe = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    if not Path(exe).exists():
        pytest.skip("the rerun CLI (rerun-sdk) is not installed")
    out = short_run("single_lift", duration=4.0).out
    p = subprocess.run(
        [exe, "mcap", "check", "--full", str(out / "run.mcap")], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    rows = [
        line.split() for line in p.stdout.splitlines() if line.strip().startswith(("ok", "warn", "error"))
    ]
    assert {r[3] for r in rows} == CONTRACT_TOPICS
    assert all(r[0] == "ok" for r in rows), p.stdout


def test_sigterm_and_sigint_leave_a_valid_log(tmp_path):
    """A signal to the command line's process ends the run as interrupted, with a readable log. The two
    signals go to two processes running side by side (each process takes a second to start)."""
    import signal
    import time

    # a goal 2 km away: the run cannot end by itself (at ~140x real time single_lift reaches its goal
    # within 2 s of wall time, before the signal)
    far = tmp_path / "far.toml"
    far.write_text("duration_s = 3600.0\n[planner]\nstart_m = [0.0, 0.0, 0.0]\ngoal_m = [2000.0, 0.0, 0.0]\n")
    procs = {
        name: subprocess.Popen(
            [sys.executable, "-m", "uuvtransport.cli", "run", str(far), "--out", str(tmp_path / name)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for name in ("SIGTERM", "SIGINT")
    }
    try:
        for name in procs:
            deadline = time.time() + 60
            while not list((tmp_path / name).glob(".run.mcap.*.partial")) and time.time() < deadline:
                time.sleep(0.1)
        time.sleep(1.5)
        for name, p in procs.items():
            p.send_signal(getattr(signal, name))
        for p in procs.values():
            p.communicate(timeout=60)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    for name, p in procs.items():
        assert p.returncode == {"SIGTERM": 143, "SIGINT": 130}[name]  # a scheduler sees it did not finish
        out = tmp_path / name
        s = json.loads((out / "summary.json").read_text())
        assert s["status"] == "interrupted" and name in s["reason"], name
        msgs, meta, _ = _read(out / "run.mcap")
        assert json.loads(meta["summary"]["json"])["status"] == "interrupted"
        assert max(lt for _, lt, _ in msgs) > 0


def test_exception_in_the_loop_closes_the_log(tmp_path):
    sc = load_scenario("single_lift")

    def boom(t, m, d):
        if t > 1.0:
            raise RuntimeError("sensor fault")

    with pytest.raises(RuntimeError):
        run(sc, tmp_path, duration=3.0, progress=False, on_tick=boom)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "error" and "sensor fault" in s["reason"]
    msgs, meta, _ = _read(tmp_path / "run.mcap")
    assert json.loads(meta["summary"]["json"])["status"] == "error"
    assert any(t == "/uuvtransport/state" for t, _, _ in msgs)


def test_shipped_files_resolve_from_any_folder(tmp_path):
    """Run from outside the repository, the package (installed or not) finds its models and scenarios."""
    code = (
        "import uuvtransport, uuvtransport.paths as p; "
        "m = p.resource_path('models'); s = p.resource_path('scenarios'); "
        "print(uuvtransport.__file__); print(m); "
        "assert (m / 'uuv.xml').is_file() and (m / 'payload_double.xml').is_file(); "
        "assert (s / 'single_lift.toml').is_file() and list((s / 'regression').glob('*.bounds.toml'))"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr


def test_measurement_gives_the_reference_kinematics_along_a_run():
    """`Measurer` (its kernel, reading MuJoCo's arrays by id) against reference.control.vehicle_kinematics
    on the same bodies' rotations and free-joint velocities, along 3 s of a real run (every tick); the
    roll (the kernel's atan2 of the rotation's last row) against the angle from e3 to the body's y axis."""
    from uuvtransport.model.scene import build_scene
    from uuvtransport.reference.control import vehicle_kinematics
    from uuvtransport.sim.build import initial_state
    from uuvtransport.sim.measure import Measurer

    sc = load_scenario("single_lift")
    # the ids are looked up by name, so a scene built the same way has the run's ids
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    m = Measurer(scene, sc.vehicle.hand_offset_m)
    dofs = scene.vehicle_dof[:, None] + np.arange(6)
    rates, logged = [], []

    def compare(t, model, data):
        a = m(data)
        want = vehicle_kinematics(
            data.xmat[scene.vehicle_bodies].reshape(-1, 3, 3), data.qvel[dofs], sc.vehicle.hand_offset_m
        )
        for f, y in zip(("hand_vel", "theta", "phi", "eta", "roll"), want, strict=True):
            np.testing.assert_allclose(getattr(a, f), y, rtol=1e-10, atol=1e-12, err_msg=f)
        np.testing.assert_array_equal(a.hand_pos, data.site_xpos[scene.hand_sites])
        rates.append(float(np.abs(a.eta[:, 1:]).max()))
        logged.append(a.roll.copy())

    run(sc, None, duration=3.0, progress=False, on_tick=compare)
    assert len(rates) > 50 and max(rates) > 0.05  # the vehicles were pitching and turning
    assert np.abs(np.array(logged)).max() > 1e-3  # and rolling


def test_running_metrics_fold_the_reference_tick_figures():
    """`update_metrics` folds each tick's figures (reference.control.tick_figures) into the running
    ones: the per-tick maximum error and taut flags, the sums, the maxima and the slack events."""
    from uuvtransport.control.interface import Command, Measurement, Reference
    from uuvtransport.guidance.formation import EDGES
    from uuvtransport.reference.control import tick_figures
    from uuvtransport.sim.live import SLACK_TENSION_N, LiveMetrics, update_metrics

    rng = np.random.default_rng(3)
    limits = np.array([40.0, 15.0, 10.0])
    m = LiveMetrics(tolerance=0.1, limits=limits, n_ticks=200)
    sq = effort = tmax = swing = 0.0
    slack, prev = 0, None
    for i in range(200):
        hand = rng.normal(0.0, 2.0, (4, 3))
        payload = hand.mean(axis=0) + rng.normal(0.0, 2.0, 3)
        meas = Measurement(
            t=0.05 * i, hand_pos=hand, hand_vel=np.zeros((4, 3)), body_pos=hand, theta=np.zeros(4),
            phi=np.zeros(4), eta=np.zeros((4, 3)), payload_pos=payload, payload_vel=np.zeros(3),
        )  # fmt: skip
        ref = Reference(
            waypoint=payload, waypoint_vel=np.zeros(3), edges=EDGES, d=rng.uniform(1.0, 3.0, 9),
            d_dot=np.zeros(9), shape=np.zeros((5, 3)), scale=1.0,
        )  # fmt: skip
        cmd = Command(tau_bar=rng.uniform(-50.0, 50.0, (4, 3)), tau_hand=np.zeros((4, 3)))
        tension = np.maximum(rng.normal(3.0, 4.0, 4), 0.0)
        update_metrics(m, meas, ref, cmd, tension, 0.05, None)
        e, s, t, u, w, taut = tick_figures(
            hand, payload, EDGES, ref.d, tension, SLACK_TENSION_N, cmd.tau_bar, limits
        )
        assert m.max_err[i] == pytest.approx(e, rel=1e-13)
        np.testing.assert_array_equal(m.tauts[i], taut)
        sq, effort, tmax, swing = sq + s, effort + 0.05 * u, max(tmax, t), max(swing, w)
        slack += 0 if prev is None else int((prev & ~taut).sum())
        prev = taut
    assert (m.sq_err_sum, m.effort) == pytest.approx((sq, effort), rel=1e-12)
    assert m.max_tension == pytest.approx(tmax, rel=1e-13) and m.max_swing == pytest.approx(swing, rel=1e-12)
    assert m.sq_err_n == 200 * 9 and m.slack_events == slack > 10  # cables went slack and taut many times


def test_sphere_gaps_kernel_gives_the_numpy_gaps():
    """`kernels.metrics.sphere_gaps` (the clearance's coarse pass) against the numpy expression."""
    from uuvtransport.kernels.metrics import sphere_gaps

    rng = np.random.default_rng(9)
    xpos, rb = rng.normal(0.0, 5.0, (30, 3)), rng.uniform(0.1, 3.0, 30)
    xpos[10] = xpos[3] + 0.1  # an overlapping pair
    g, o = np.array([3, 7, 8, 1, 0]), np.array([10, 12, 29, 4])
    out = np.empty((5, 4))
    sphere_gaps(xpos, g, o, rb, out)
    ref = np.linalg.norm(xpos[g][:, None] - xpos[o][None], axis=-1) - rb[g][:, None] - rb[o][None]
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=1e-13)
    assert (out < 0).any() and (out > 0).any()
