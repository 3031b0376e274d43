"""How runs end: nothing lost, nothing silent (temporaries, locks, NaN, signals, write failures)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uuvtransport import Simulation, load_scenario
from uuvtransport.control.interface import N_VEHICLES, Command
from uuvtransport.errors import OutputError
from uuvtransport.io.log import read_run
from uuvtransport.sim.loop import run
from uuvtransport.sim.observers import McapRecorder

SHORT = {"duration_s": 1.0}


@pytest.fixture(scope="module")
def sc():
    return load_scenario("single_lift", overrides=SHORT)


class _NaNAfter:
    """Commands NaN from t_bad on (as a controller fed an overflowing planner would)."""

    def __init__(self, t_bad: float) -> None:
        self.t_bad = t_bad

    def reset(self, seed: int) -> None:
        pass

    def __call__(self, meas, ref, dt) -> Command:
        tau = np.zeros((N_VEHICLES, 3))
        if meas.t >= self.t_bad:
            tau[2, 1] = np.nan
        return Command(tau_bar=tau, tau_hand=np.zeros((N_VEHICLES, 3)))


def test_a_nonfinite_command_ends_the_run_as_diverged_and_the_summary_is_strict_json(sc, tmp_path):
    r = run(sc, tmp_path, progress=False, controller=_NaNAfter(0.475))
    s = r.summary
    assert s["status"] == "diverged"
    assert "non-finite command (tau_bar)" in s["reason"] and "t = 0.500 s" in s["reason"]
    text = (tmp_path / "summary.json").read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    rec = read_run(tmp_path / "run.mcap")
    assert rec.t[-1] < 0.5 + 1e-9  # nothing after the bad tick was logged as state


def test_a_nonfinite_reference_is_named(sc):
    class NaNPlanner:
        def __init__(self) -> None:
            from uuvtransport.sim.build import make_planner

            self.inner = make_planner(sc)

        def __call__(self, t, dt, payload):
            import dataclasses

            ref = self.inner(t, dt, payload)
            return dataclasses.replace(ref, waypoint=np.full(3, np.inf)) if t > 0.3 else ref

    s = Simulation(sc, planner=NaNPlanner()).run(seed=1).summary
    assert s.status == "diverged" and "non-finite reference (waypoint)" in s.reason


def test_planted_symlinks_are_never_followed(sc, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    for name in (".run.mcap.partial", ".summary.json.tmp", "run.mcap", "summary.json"):
        (out / name).symlink_to(victim)
    run(sc, out, progress=False)
    assert victim.read_text() == "precious"
    assert not (out / "run.mcap").is_symlink() and not (out / "summary.json").is_symlink()
    assert read_run(out / "run.mcap").t.size > 0
    assert not list(out.glob(".run.mcap.*.partial"))


def test_a_second_run_into_the_same_folder_is_refused(sc, tmp_path):
    first = McapRecorder(tmp_path)
    with pytest.raises(OutputError, match="another run is writing"):
        McapRecorder(tmp_path)
    first._unlock()
    McapRecorder(tmp_path)._unlock()  # free again once the first let go


@pytest.mark.parametrize("where", ["file", "below_file", "empty"])
def test_an_output_folder_that_cannot_be_one_is_refused(tmp_path, where):
    f = tmp_path / "f"
    f.write_text("x")
    out = {"file": f, "below_file": f / "sub", "empty": ""}[where]
    with pytest.raises(OutputError):
        McapRecorder(out)
    assert f.read_text() == "x"


def test_mujoco_warnings_go_to_the_runs_events_not_the_working_folder(sc, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)

    def kick(t, m, d):
        if t > 0.4:
            d.qacc_warmstart[:] = np.nan  # poisons the solver's start: MuJoCo warns and resets
            d.qvel[:] = np.nan

    r = run(sc, tmp_path / "out", progress=False, on_tick=kick)
    assert r.summary["status"] == "diverged"
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    rec = read_run(tmp_path / "out" / "run.mcap")
    assert any("MuJoCo warning" in e[2] for e in rec.events), rec.events


def test_a_file_size_limit_leaves_a_summary_and_names_the_file(tmp_path):
    # a child process: the limit (and SIGXFSZ) must not touch the test runner
    code = (
        "import resource, sys\n"
        "from uuvtransport.cli import main\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))\n"
        f"sys.exit(main(['run', 'single_lift', '--duration', '20', '--out', {str(tmp_path / 'o')!r}]))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 1, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip() and "compiling kernels" not in ln]
    assert len(lines) == 1 and ".run.mcap." in lines[0] and "could not be written" in lines[0], p.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert "no log" in s["reason"]
    assert not (tmp_path / "o" / "run.mcap").exists() and not list((tmp_path / "o").glob("*.partial"))


def _start_far_run(tmp_path: Path, settle_s: float) -> tuple[subprocess.Popen, Path]:
    """A `uuvtransport run` process that cannot end by itself (a goal 2 km away), once it is logging."""
    far = tmp_path / "far.toml"
    far.write_text("duration_s = 3600.0\n[planner]\nstart_m = [0.0, 0.0, 0.0]\ngoal_m = [2000.0, 0.0, 0.0]\n")
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-m", "uuvtransport.cli", "run", str(far), "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 120
    while not list(out.glob(".run.mcap.*.partial")) and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(settle_s)
    return p, out


# seed 0 in the default suite; the other moments the second signal lands at, with the slow runs
@pytest.mark.parametrize(
    "seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)]
)
def test_a_second_sigint_while_closing_still_leaves_a_whole_log(tmp_path, seed):
    p, out = _start_far_run(tmp_path, settle_s=0.5)
    p.send_signal(signal.SIGINT)
    time.sleep(np.random.default_rng(seed).uniform(0.002, 0.010))  # during the closing
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=120)
    assert p.returncode == 130
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert read_run(out / "run.mcap").t.size > 0
    assert not list(out.glob("*.partial"))


def test_sighup_ends_the_run_like_sigterm(tmp_path):
    p, out = _start_far_run(tmp_path, settle_s=0.3)
    p.send_signal(signal.SIGHUP)
    p.communicate(timeout=120)
    assert p.returncode == 129
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and "SIGHUP" in s["reason"]


def test_a_video_that_cannot_start_never_costs_the_run(tmp_path, monkeypatch, cli):
    import uuvtransport.viz.render as render

    def no_egl(*a, **k):
        raise RuntimeError("eglInitialize failed\nmore detail")

    monkeypatch.setattr(render, "VideoWriter", no_egl)
    r = cli("run", "single_lift", "--duration", "1", "--video", "--out", tmp_path / "o")
    assert r.code == 0, r.err
    lines = [ln for ln in r.err.splitlines() if ln.strip() and "compiling kernels" not in ln]
    assert len(lines) == 1 and "run.mp4" in lines[0] and "eglInitialize failed" in lines[0], r.err
    assert read_run(tmp_path / "o" / "run.mcap").t.size > 0
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "timeout"
    assert not (tmp_path / "o" / "run.mp4").exists()


def test_the_log_carries_the_tension_peaks_the_summary_reports(tmp_path):
    from uuvtransport.paths import scenario_path

    # a snatch: a peak far above what a 5 Hz sample of the tension sees
    sc = load_scenario(scenario_path("regression/snatch_single"), overrides={"duration_s": 20.0})
    r = run(sc, tmp_path, progress=False)
    rec = read_run(tmp_path / "run.mcap")
    assert rec.peak_tension is not None and rec.peak_tension.shape == rec.tension.shape
    assert np.all(rec.peak_tension >= rec.tension - 1e-9)
    assert float(rec.peak_tension.max()) == pytest.approx(r.summary["max_cable_tension_n"], rel=1e-12)
    assert float(rec.tension.max()) < 0.8 * r.summary["max_cable_tension_n"]  # what the samples miss
