"""The run loop, its outputs (run.mcap, summary.json) and the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from uuvtransport.cli import main
from uuvtransport.config.schema import Sim, load_scenario, parse_scenario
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


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    sc = load_scenario("single_lift")
    result = run(sc, out, duration=4.0, progress=False, command_line="test")
    return sc, result, out


def _read(path: Path):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        msgs = [(ch.topic, msg.log_time, proto) for _, ch, msg, proto in reader.iter_decoded_messages()]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    return msgs, meta, summary


def test_run_writes_summary_with_contract_fields(short_run):
    sc, result, out = short_run
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= s.keys()
    assert s["status"] in STATUSES
    assert s["sim_time_s"] == pytest.approx(4.0, abs=sc.sim.timestep_s * sc.substeps)
    assert s["steps"] == round(s["sim_time_s"] / sc.sim.timestep_s)
    assert s == json.loads(json.dumps(result.summary, default=float))
    assert not list(out.glob(".*partial"))  # the temporary file was renamed


def test_mcap_decodes_with_standard_readers(short_run):
    sc, _, out = short_run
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


def test_same_seed_same_log(tmp_path):
    sc = load_scenario("single_lift")
    a = run(sc, tmp_path / "a", duration=2.0, progress=False)
    b = run(sc, tmp_path / "b", duration=2.0, progress=False)
    ma, _, _ = _read(a.mcap_path)
    mb, _, _ = _read(b.mcap_path)
    assert [(t, lt, p.SerializeToString()) for t, lt, p in ma] == [
        (t, lt, p.SerializeToString()) for t, lt, p in mb
    ]
    c = run(sc, tmp_path / "c", duration=2.0, progress=False, seed=sc.seed + 1)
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

    dt = Sim().timestep_s  # the default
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


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(
        [sys.executable, "-m", "uuvtransport.cli", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )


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
def test_bad_scenario_is_refused_cleanly(tmp_path, content, key):
    bad = tmp_path / "bad.toml"
    bad.write_text(content)
    out = tmp_path / "out"
    for cmd in (
        ["check", str(bad)],
        ["run", str(bad), "--out", str(out)],
        ["export-model", str(bad), "-o", str(out / "x.xml")],
    ):
        p = _cli(*cmd, cwd=tmp_path)
        assert p.returncode == 2, p.stderr
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1, p.stderr
        assert str(bad) in lines[0] and key in lines[0]
        assert "Traceback" not in p.stderr
    assert not out.exists()


def test_missing_file_and_bad_arguments(tmp_path):
    p = _cli("run", str(tmp_path / "nope.toml"), cwd=tmp_path)
    assert p.returncode == 2 and "nope.toml" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    p = _cli("run", "--duration", "-3", cwd=tmp_path)
    assert p.returncode == 2 and "--duration" in p.stderr
    p = _cli("frobnicate", cwd=tmp_path)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "runs").exists()


def test_bad_input_keeps_earlier_outputs(tmp_path):
    out = tmp_path / "out"
    assert main(["run", "single_lift", "--out", str(out), "--duration", "0.5"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = -1")
    assert main(["run", str(bad), "--out", str(out)]) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_cli_run_check_and_export_from_any_folder(tmp_path):
    p = _cli("run", "--out", "o", "--duration", "1", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "o" / "run.mcap").exists() and (tmp_path / "o" / "summary.json").exists()
    assert "status" in p.stdout
    p = _cli("check", "single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    p = _cli("export-model", "dense_disturbance", "-o", "scene.xml", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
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
    _, _, out = short_run
    p = subprocess.run(
        [exe, "mcap", "check", "--full", str(out / "run.mcap")], capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stderr
    rows = [
        line.split() for line in p.stdout.splitlines() if line.strip().startswith(("ok", "warn", "error"))
    ]
    assert {r[3] for r in rows} == CONTRACT_TOPICS
    assert all(r[0] == "ok" for r in rows), p.stdout


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT"])
def test_sigterm_leaves_a_valid_log(tmp_path, signame):
    import signal
    import time

    # a goal 2 km away: the run cannot end by itself (at ~140x real time single_lift reaches its goal
    # within 2 s of wall time, before the signal)
    far = tmp_path / "far.toml"
    far.write_text("duration_s = 3600.0\n[planner]\nstart_m = [0.0, 0.0, 0.0]\ngoal_m = [2000.0, 0.0, 0.0]\n")
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "uuvtransport.cli", "run", str(far), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not (out / ".run.mcap.partial").exists() and time.time() < deadline:
        time.sleep(0.1)
    time.sleep(1.5)
    p.send_signal(getattr(signal, signame))
    p.communicate(timeout=60)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and signame in s["reason"]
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
    on the same bodies' rotations and free-joint velocities, along 3 s of a real run (every tick)."""
    from uuvtransport.model.scene import build_scene
    from uuvtransport.reference.control import vehicle_kinematics
    from uuvtransport.sim.build import initial_state
    from uuvtransport.sim.measure import Measurer

    sc = load_scenario("single_lift")
    # the ids are looked up by name, so a scene built the same way has the run's ids
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    m = Measurer(scene, sc.vehicle.hand_offset_m)
    dofs = scene.vehicle_dof[:, None] + np.arange(6)
    rates = []

    def compare(t, model, data):
        a = m(data)
        want = vehicle_kinematics(
            data.xmat[scene.vehicle_bodies].reshape(-1, 3, 3), data.qvel[dofs], sc.vehicle.hand_offset_m
        )
        for f, y in zip(("hand_vel", "theta", "phi", "eta"), want, strict=True):
            np.testing.assert_allclose(getattr(a, f), y, rtol=1e-10, atol=1e-12, err_msg=f)
        np.testing.assert_array_equal(a.hand_pos, data.site_xpos[scene.hand_sites])
        rates.append(float(np.abs(a.eta[:, 1:]).max()))

    run(sc, None, duration=3.0, progress=False, on_tick=compare)
    assert len(rates) > 50 and max(rates) > 0.05  # the vehicles were pitching and turning


def test_running_metrics_fold_the_reference_tick_figures():
    """`_update_metrics` folds each tick's figures (reference.control.tick_figures) into the running
    ones: the per-tick maximum error and taut flags, the sums, the maxima and the slack events."""
    from uuvtransport.control.interface import Command, Measurement, Reference
    from uuvtransport.guidance.formation import EDGES
    from uuvtransport.reference.control import tick_figures
    from uuvtransport.sim.live import SLACK_TENSION_N, _Metrics, _update_metrics

    rng = np.random.default_rng(3)
    limits = np.array([40.0, 15.0, 10.0])
    m = _Metrics(tolerance=0.1, limits=limits, n_ticks=200)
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
        _update_metrics(m, meas, ref, cmd, tension, 0.05, None)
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


def test_log_templates_write_the_bytes_of_built_messages(tmp_path):
    """`RunLog`'s in-place templates against messages built from keyword arguments: the same bytes,
    across ticks that change every value (zeros included), both controller layouts and a change of
    the edge set."""
    from mcap.reader import make_reader as reader

    from uuvtransport.io.log import RunLog

    rng = np.random.default_rng(4)
    frames = ["uuv_1", "uuv_2", "uuv_3", "uuv_4", "payload", "waypoint"]
    calls = []
    for i in range(6):
        zero = i == 3  # all-zero values: proto3 leaves them out, both ways
        r = (lambda *shape: np.zeros(shape)) if zero else (lambda *shape: rng.normal(size=shape))
        calls.append(("tf", (0.2 * i, r(6, 3), r(6, 4)), {}))
        phi = None if i == 4 else r(4, 12)
        calls.append(("control", (0.2 * i,), dict(
            tau_bar=r(4, 3), tau_hand=r(4, 3), phi_hat=phi, w_hat_norm=None if phi is None else r(4),
            disturbance_estimate=None if phi is None else r(4, 3), disturbance_true=r(4, 3),
        )))  # fmt: skip
        calls.append(("scene_cables", (0.2 * i,), dict(tow=r(4, 3), hook=r(4, 3), rgba=np.abs(r(4, 4)))))
        calls.append(("cables", (0.2 * i,), dict(
            tension=np.abs(r(4)), length=r(4), taut=r(4) > 0, broken=r(4) > 1.0, rest_length=r(4),
        )))  # fmt: skip
        centers = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [0.2 * i, 0.0, 1.0]])  # one moving
        calls.append(("obstacles", (0.2 * i,), dict(
            names=["a", "b", "c"], center=centers, size=np.ones((3, 3)), exponents=np.ones((3, 3)),
            velocity=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]),
        )))  # fmt: skip
        calls.append(("state", (0.2 * i,), dict(
            hand=r(4, 3), body=r(4, 3), payload=r(3), payload_velocity=r(3), waypoint=r(3),
            waypoint_velocity=r(3), hand_velocity=r(4, 3), pitch=r(4), heading=r(4), roll=r(4),
            payload_swing_deg=float(r(1)[0]), current=r(3),
        )))  # fmt: skip
        edges = np.array([[0, 1], [1, 2], [0, 4]]) if i < 2 else np.array([[0, 1], [0, 4]])
        calls.append(("formation", (0.2 * i,), dict(
            edges=edges, desired=r(len(edges)), actual=r(len(edges)), scale=float(r(1)[0]),
        )))  # fmt: skip
    out = []
    for templates in (True, False):
        path = tmp_path / f"{templates}.mcap"
        log = RunLog(path, {}, "", frames)
        log.templates = templates
        for name, args, kw in calls:
            getattr(log, name)(*args, **kw)
        log.close()
        with open(path, "rb") as f:
            out.append([(c.topic, m.log_time, m.data) for _, c, m in reader(f).iter_messages()])
    assert len(out[0]) == len(calls)
    assert out[0] == out[1]
