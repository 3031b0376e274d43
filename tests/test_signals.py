"""One signal policy for every long command (uuvtransport.signals): SIGINT, SIGTERM and SIGHUP end
run, sweep, regression, validate, render and plot with 130, 143 and 129, what is done is kept, a
second signal changes nothing, and no worker outlives its parent, not even one killed with SIGKILL.

Why these checks are independent of the code under test: each command runs in its own process and
gets a real signal from outside, as a terminal (the whole process group) or a scheduler (the
parent alone) sends it; what is checked is the exit status the operating system reports, the
files left on disk (read back with the standard MCAP reader and pyarrow) and the process table
(/proc), none of which the policy's own code computes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from uuvtransport.io.log import read_run

REPO = Path(__file__).resolve().parents[1]
STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}
TRIED: list[str] = []  # each signal delivery below, for the report (test_zz_counts prints them)

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="signals and /proc: Linux")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _start(argv: list[str], **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        start_new_session=True,  # its own process group, as a terminal's Ctrl-C reaches it
        **kw,
    )


def _wait_for(cond, proc: subprocess.Popen, timeout: float = 180.0) -> None:
    deadline = time.time() + timeout
    while not cond():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the command ended before the signal (rc {proc.returncode}): {err[-2000:]}")
        if time.time() > deadline:
            proc.kill()
            pytest.fail("the command never got to the point where the signal is sent")
        time.sleep(0.05)


def _send(proc: subprocess.Popen, sig: int, group: bool, label: str) -> None:
    (os.killpg if group else os.kill)(proc.pid, sig)
    TRIED.append(f"{label}: {signal.Signals(sig).name} to the {'group' if group else 'parent'}")


def _children(pid: int) -> list[int]:
    """The processes whose parent is pid (from /proc, independent of the code under test)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _workers(pid: int) -> list[int]:
    """The pool's worker processes among pid's children (multiprocessing's spawned ones, not its
    resource tracker, which leaves by itself once its parent has gone)."""
    out = []
    for c in _children(pid):
        try:
            cmd = Path(f"/proc/{c}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmd:
            out.append(c)
    return out


def _gone(pids: list[int], within_s: float = 30.0) -> bool:
    deadline = time.time() + within_s
    while any(_alive(p) for p in pids) and time.time() < deadline:
        time.sleep(0.1)
    return not any(_alive(p) for p in pids)


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"  # a zombie has ended (its reaper may be slow)


def _far_sweep(tmp: Path, durations: list[float]) -> Path:
    """A sweep whose runs have these durations; the long ones cannot reach their goal 2 km away."""
    base = tmp / "far.toml"
    base.write_text("seed = 2\n[planner]\nstart_m = [0.0, 0.0, 0.0]\ngoal_m = [2000.0, 0.0, 0.0]\n")
    f = tmp / "s.toml"
    f.write_text(f'base = "{base}"\n[grid]\nduration_s = {json.dumps(durations)}\n')
    return f


LONG = 1e5  # s simulated: a run that cannot end before the signal (it would take ~30 min here)


def _logging(out: Path, n: int, finished: int = 0):
    """True once n runs of the sweep in `out` are writing their logs (a .run.mcap.*.partial each)
    and `finished` runs are in its runs.jsonl."""

    def ready() -> bool:
        wal = out / "runs.jsonl"
        done = len(wal.read_text().splitlines()) if wal.exists() else 0
        return done >= finished and len(list((out / "runs").glob("*/.run.mcap.*.partial"))) >= n

    return ready


def _check_sweep_kept(out: Path, short: int, long_: int) -> None:
    """What is done is kept: the short runs in the table and the log, the long ones closed whole."""
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == short and {r["status"] for r in rows} == {"timeout"}, rows
    wal = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    assert len(wal) == short and all(r["status"] != "interrupted" for r in wal)
    status = {d: json.loads((d / "summary.json").read_text())["status"] for d in (out / "runs").iterdir()}
    stopped = [d for d, s in status.items() if s == "interrupted"]
    assert len(stopped) == long_, [p.name for p in (out / "runs").iterdir()]
    for d in stopped:
        assert read_run(d / "run.mcap").t.size > 0  # a whole, readable log of the stopped run
    assert not list(out.rglob("*.partial"))


# -------------------------------------------------------------------------------------- sweep


@pytest.mark.parametrize(
    ("sig", "second"),
    [  # SIGHUP then SIGINT in the default suite; each signal alone (a run's own tests cover them) slow
        pytest.param(signal.SIGINT, None, marks=pytest.mark.slow),
        pytest.param(signal.SIGTERM, None, marks=pytest.mark.slow),
        (signal.SIGHUP, signal.SIGINT),
    ],
)
def test_sweep_with_one_worker_stops_on_a_signal_and_keeps_what_finished(tmp_path, sig, second):
    """`sweep --workers 1` used to swallow Ctrl-C (the run in flight ended `interrupted`, the rest ran,
    exit 0): now it stops as with many workers."""
    out = tmp_path / "out"
    f = _far_sweep(tmp_path, [0.2, 0.3, LONG, LONG + 1])
    p = _start(["-m", "uuvtransport.cli", "sweep", str(f), "--out", str(out), "--workers", "1", "--mcap"])
    _wait_for(_logging(out, 1, finished=2), p)  # the short runs are done, the first long one logs
    _send(p, sig, group=False, label="sweep --workers 1")
    if second is not None:
        time.sleep(0.005)
        _send(p, second, group=False, label="sweep --workers 1, a second signal")
    outp, err = p.communicate(timeout=120)
    assert p.returncode == STATUS[sig], err
    assert err.strip().splitlines() == ["uuvtransport: interrupted"], err
    assert "2 runs (2 run now, 0 found done): timeout 2" in outp, outp
    _check_sweep_kept(out, short=2, long_=1)


@pytest.mark.parametrize(
    ("sig", "group"), [(signal.SIGINT, True), pytest.param(signal.SIGTERM, False, marks=pytest.mark.slow)]
)
def test_sweep_with_two_workers_stops_the_same_way(tmp_path, sig, group):
    """Ctrl-C (the whole group) or SIGTERM to the parent alone, followed by a second one: the runs
    in flight in both workers end whole, the finished one is kept, the workers are gone."""
    out = tmp_path / "out"
    f = _far_sweep(tmp_path, [0.2, LONG, LONG + 1, LONG + 2])
    p = _start(["-m", "uuvtransport.cli", "sweep", str(f), "--out", str(out), "--workers", "2", "--mcap"])
    _wait_for(_logging(out, 2, finished=1), p)
    workers = _workers(p.pid)
    _send(p, sig, group=group, label="sweep --workers 2")
    time.sleep(0.005)
    _send(p, sig, group=group, label="sweep --workers 2, a second signal")
    outp, err = p.communicate(timeout=120)
    assert p.returncode == STATUS[sig], err
    assert err.strip().splitlines() == ["uuvtransport: interrupted"], err
    assert "1 runs (1 run now, 0 found done): timeout 1" in outp, outp
    _check_sweep_kept(out, short=1, long_=2)
    assert len(workers) == 2 and _gone(workers, within_s=5.0), workers


def test_no_worker_outlives_a_parent_killed_with_sigkill(tmp_path):
    out = tmp_path / "out"
    f = _far_sweep(tmp_path, [LONG, LONG + 1])
    p = _start(["-m", "uuvtransport.cli", "sweep", str(f), "--out", str(out), "--workers", "2", "--mcap"])
    _wait_for(_logging(out, 2), p)
    workers = _workers(p.pid)
    assert len(workers) == 2, workers
    _send(p, signal.SIGKILL, group=False, label="sweep --workers 2 (parent killed)")
    p.communicate(timeout=60)
    assert _gone(workers, within_s=60.0), "a worker outlived its parent"
    # an orphaned worker closes the run it held before it goes (its log is whole)
    for d in (out / "runs").iterdir():
        assert json.loads((d / "summary.json").read_text())["status"] == "interrupted"
        assert read_run(d / "run.mcap").t.size > 0


# --------------------------------------------------------------------------------- regression


def test_sigterm_on_regression_with_two_workers_is_143_and_leaves_no_worker(tmp_path):
    cases = tmp_path / "cases"
    cases.mkdir()
    text = (REPO / "scenarios" / "regression" / "snatch_single.toml").read_text()
    for name in ("long_a", "long_b"):
        (cases / f"{name}.toml").write_text(text.replace("duration_s = 25.0", f"duration_s = {LONG}"))
    wrapper = (
        "import sys; from pathlib import Path; from uuvtransport.regression import suite; "
        "suite.cases_dir = lambda: Path(sys.argv[1]); sys.exit(suite.main(sys.argv[2:]))"
    )
    runs = tmp_path / "runs"
    p = _start(["-c", wrapper, str(cases), "-j", "2", "--json", str(tmp_path / "r.json"), "--out", str(runs)])
    _wait_for(lambda: len(list(runs.glob("*/.run.mcap.*.partial"))) == 2, p)
    workers = _workers(p.pid)
    _send(p, signal.SIGTERM, group=False, label="regression -j 2")
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err
    assert err.strip().splitlines() == ["uuvtransport regression: interrupted"], err
    assert len(workers) == 2 and _gone(workers, within_s=5.0), workers
    assert not (tmp_path / "r.json").exists()  # an interrupted suite reports no results
    for case in ("long_a", "long_b"):  # what was done is kept: each stopped run's log is whole
        assert json.loads((runs / case / "summary.json").read_text())["status"] == "interrupted"


# ------------------------------------------------------------------------------------------ run


def test_sigterm_ends_a_run_with_143_and_a_whole_log(tmp_path):
    far = tmp_path / "far.toml"
    far.write_text(
        f"duration_s = {LONG}\n[planner]\nstart_m = [0.0, 0.0, 0.0]\ngoal_m = [2000.0, 0.0, 0.0]\n"
    )
    out = tmp_path / "out"
    p = _start(["-m", "uuvtransport.cli", "run", str(far), "--out", str(out)])
    _wait_for(lambda: bool(list(out.glob(".run.mcap.*.partial"))), p)
    _send(p, signal.SIGTERM, group=False, label="run")
    p.communicate(timeout=120)
    assert p.returncode == 143
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["reason"].startswith("SIGTERM")
    assert read_run(out / "run.mcap").t.size > 0


# ----------------------------------------------------------------------- validate, plot, render

# Each command runs as itself (`uuvtransport.cli.main`) with one slow spot put in (a case, a figure, a
# frame that takes a while), so that the signal surely lands while it works; what is checked is
# the command's own handling: the exit status, one line, and whole files or none.
_SLOW = {
    "validate": (
        "from uuvtransport.validation import command as validate\n"
        "def slow(fast=False):\n"
        "    print('working', flush=True); time.sleep(600)\n"
        "validate.run_cases = slow\n"
    ),
    "plot": (
        "from uuvtransport.viz import plot\n"
        "def slowly(make):\n"
        "    def f(*a):\n"
        "        fig = make(*a); print('working', flush=True); time.sleep(1.0); return fig\n"
        "    return f\n"
        "plot._MAKERS = {k: slowly(v) for k, v in plot._MAKERS.items()}\n"
    ),
    "render": (
        "from uuvtransport.viz import render\n"
        "frame = render.LogFrames.frame\n"
        "def slow(self, t, **kw):\n"
        "    print('working', flush=True); time.sleep(0.05); return frame(self, t, **kw)\n"
        "render.LogFrames.frame = slow\n"
    ),
}


@pytest.fixture(scope="module")
def log(short_run) -> Path:
    return short_run("single_lift", duration=4.0).mcap


@pytest.mark.parametrize(
    ("command", "sig"),
    [("validate", signal.SIGTERM), ("plot", signal.SIGHUP), ("render", signal.SIGINT)],
)
def test_validate_plot_and_render_stop_on_a_signal_with_whole_files(tmp_path, log, command, sig):
    out = tmp_path / "out"
    argv = {
        "validate": ["validate", "--fast", "--json", str(out / "v.json"), "--md", str(out / "v.md")],
        "plot": ["plot", str(log), "-o", str(out)],
        "render": ["render", str(log), "-o", str(out / "v.mp4"), "--width", "64", "--height", "48"],
    }[command]
    # the console script's own entry point (uuvtransport.cli.script), with the slow spot put in first
    code = f"import sys, time\n{_SLOW[command]}from uuvtransport.cli import script\n"
    code += f"sys.argv = ['uuvtransport', *{argv!r}]\nscript()\n"
    p = _start(["-c", code])
    assert p.stdout is not None
    for _ in range({"validate": 1, "plot": 2, "render": 3}[command]):  # a figure or frames first
        assert p.stdout.readline().strip() == "working", p.stderr.read() if p.poll() is not None else ""
    _send(p, sig, group=True, label=command)
    time.sleep(0.005)
    _send(p, sig, group=True, label=f"{command}, a second signal")
    _, err = p.communicate(timeout=120)
    assert p.returncode == STATUS[sig], err
    assert err.strip().splitlines() == ["uuvtransport: interrupted"], err
    assert not list(tmp_path.rglob("*.partial"))
    if command == "validate":
        assert not out.exists() or not list(out.iterdir())  # no report of cases that did not run
    elif command == "plot":
        figs = list(out.iterdir())
        assert figs and all(f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for f in figs)  # whole ones
    else:
        import imageio_ffmpeg

        # what was rendered is kept: a whole MP4 of the frames made before the signal, not all 151
        # (4 s at 30 fps and the 1 s status hold), counted by ffmpeg itself
        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out / "v.mp4"))
        assert 2 <= frames < 151, frames


def test_zz_counts():
    """What the tests above sent (run with -s to see it; the report quotes it)."""
    print(f"\nsignal tests: {len(TRIED)} signals delivered:\n  " + "\n  ".join(TRIED))
