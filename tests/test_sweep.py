"""Sweeps: sweep files checked before any run, runs expanded with stable ids, the local pool and Ray
giving the same figures, results.parquet resumable, a failing run a row of its own."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from uuvtransport.config.schema import ScenarioError
from uuvtransport.sweep import parse_sweep, run_sweep
from uuvtransport.sweep.engine import WorkerDied, imap_unordered
from uuvtransport.sweep.report import main as report_main
from uuvtransport.sweep.report import recovered, summarize
from uuvtransport.sweep.spec import load_sweep
from uuvtransport.sweep.table import read_wal

DURATION = 2.0  # s simulated per run: enough for a formation figure, cheap in a pool
# figures that depend on the machine's load, not on the run
TIMING = ("wall_s", "wall_time_s", "realtime_factor")

SMALL = {
    "base": "single_lift",
    "overrides": {"duration_s": DURATION},
    "grid": {"controller.kind": ["paper", "baseline"], "seed": [1, 2]},
}


BASE = 'base = "single_lift"\n'


def _figures(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------------------------------ sweep files


def test_grid_expands_in_order_with_stable_distinct_ids():
    spec = parse_sweep(SMALL)
    assert spec.axis_keys == ("controller.kind", "seed")
    assert [tuple(r.axes.values()) for r in spec.runs] == [
        ("paper", 1),
        ("paper", 2),
        ("baseline", 1),
        ("baseline", 2),
    ]
    assert spec.runs[0].overrides == {"duration_s": DURATION, "controller.kind": "paper", "seed": 1}
    ids = [r.run_id for r in spec.runs]
    assert len(set(ids)) == 4
    assert ids == [r.run_id for r in parse_sweep(SMALL).runs]  # stable
    # growing the grid keeps the ids of the runs it had
    grown = parse_sweep({**SMALL, "grid": {"controller.kind": ["paper", "baseline"], "seed": [1, 2, 3]}})
    assert set(ids) < {r.run_id for r in grown.runs}


def test_range_linspace_and_seeded_random_axes():
    data = {
        "base": "single_lift",
        "grid": {"seed": {"range": [1, 4]}, "controller.k_a": {"linspace": [10.0, 20.0, 3]}},
        "random": {
            "n": 5,
            "seed": 7,
            "uniform": {"controller.k_v": [1.0, 2.0]},
            "choice": {"payload.variant": ["single", "double"]},
        },
    }
    spec = parse_sweep(data, validate=False)
    assert spec.grid == {"seed": [1, 2, 3], "controller.k_a": [10.0, 15.0, 20.0]}
    assert len(spec.runs) == 3 * 3 * 5
    assert spec.axis_keys[-1] == "sample"
    draws = [(r.axes["controller.k_v"], r.axes["payload.variant"]) for r in spec.runs[:5]]
    assert all(1.0 <= k <= 2.0 for k, _ in draws)
    # sample i draws the same values in every grid combination, and the seed fixes the draws
    assert draws == [(r.axes["controller.k_v"], r.axes["payload.variant"]) for r in spec.runs[5:10]]
    assert draws == [
        (r.axes["controller.k_v"], r.axes["payload.variant"])
        for r in parse_sweep(data, validate=False).runs[:5]
    ]
    other = parse_sweep({**data, "random": {**data["random"], "seed": 8}}, validate=False)
    assert draws != [(r.axes["controller.k_v"], r.axes["payload.variant"]) for r in other.runs[:5]]


@pytest.mark.parametrize(
    "text, key, expected",
    [
        ('base = "single_lift"\nfoo = 1\n', "foo", "unknown key"),
        ('[grid]\nseed = [1]\n', "base", "expected a scenario"),
        ('base = "no_such_scenario"\n', "base", "no such scenario"),
        ('base = "single_lift"\n[grid]\n"controller.k_a" = [10.0, -3.0]\n', 'grid."controller.k_a"', "≥ 0"),
        (BASE + '[grid]\n"controller.kind" = ["paper", "pid"]\n', 'grid."controller.kind"', "one of"),
        (BASE + '[grid]\n"controller.nope" = [1.0]\n', 'grid."controller.nope"', "unknown key"),
        ('base = "single_lift"\n[grid]\nseed = []\n', "grid.seed", "non-empty"),
        ('base = "single_lift"\n[grid]\nseed = { range = [3, 1] }\n', "grid.seed", "at least one value"),
        ('base = "single_lift"\n[overrides]\nduration_s = -1.0\n', "overrides.duration_s", "> 0"),
        ('base = "single_lift"\n[overrides]\nseed = 1\n[grid]\nseed = [1, 2]\n', "grid.seed", "once"),
        ('base = "single_lift"\n[random]\nseed = 1\n[random.uniform]\n"controller.k_a" = [1.0, 2.0]\n',
         "random.n", "integer ≥ 1"),
        ('base = "single_lift"\n[random]\nn = 2\n[random.uniform]\n"controller.k_a" = [3.0, 2.0]\n',
         'random.uniform."controller.k_a"', "lo ≤ hi"),
        ('base = "single_lift"\n[random]\nn = 2\n[random.normal]\n"controller.k_a" = [3.0, 2.0]\n',
         "random.normal", "expected one of"),
        ('base = "single_lift"\n[random]\nn = 2\n[random.uniform]\n"controller.k_a" = [-3.0, -2.0]\n',
         'random.uniform."controller.k_a"', "≥ 0"),
        ('base = "single_lift"\n[grid]\nseed = [1, 1]\n', "grid.seed", "distinct"),
        ("base = [", "", "valid TOML"),
    ],
)  # fmt: skip
def test_bad_sweep_files_name_the_key(tmp_path, text, key, expected):
    f = _write(tmp_path / "bad.toml", text)
    with pytest.raises(ScenarioError) as e:
        load_sweep(f)
    assert e.value.file == str(f)
    assert e.value.key == key
    assert expected in e.value.expected


def test_cli_refuses_a_bad_sweep_before_any_run(tmp_path, cli):
    f = _write(tmp_path / "bad.toml", 'base = "single_lift"\n[grid]\n"controller.k_a" = [10.0, 20.0, -1.0]\n')
    out = tmp_path / "out"
    r = cli("sweep", f, "--out", out)
    assert r.code == 2
    assert r.err_lines == [
        f'uuvtransport: error: {f}: grid."controller.k_a": expected a value ≥ 0.0, got -1.0 '
        "(in the run with controller.k_a = -1.0)"
    ]
    assert not out.exists()  # nothing ran, nothing written


def test_a_relative_base_is_found_beside_the_sweep_file(tmp_path):
    from uuvtransport.paths import scenario_path

    (tmp_path / "mine.toml").write_bytes(scenario_path("single_lift").read_bytes())
    spec = load_sweep(_write(tmp_path / "s.toml", 'base = "mine.toml"\n[grid]\nseed = [1]\n'))
    assert spec.base_path == str(tmp_path / "mine.toml")


# ---------------------------------------------------------------------------------------- engine


def _square(x: int) -> int:
    if x == 3:
        raise ValueError("three")
    return x * x


def test_imap_unordered_yields_every_item_once_and_errors_as_values():
    def on_error(i: int, exc: BaseException) -> int:
        assert isinstance(exc, ValueError) and not isinstance(exc, WorkerDied)
        return -1

    got = dict(imap_unordered(_square, range(6), workers=2, on_error=on_error, warm=False))
    assert got == {0: 0, 1: 1, 2: 4, 3: -1, 4: 16, 5: 25}
    with pytest.raises(ValueError, match="three"):
        list(imap_unordered(_square, range(6), workers=1))


# ------------------------------------------------------------------------------------ local pool


@pytest.fixture(scope="module")
def pooled(tmp_path_factory):
    """SMALL on the local pool of two workers, into a folder of its own (shared: read only)."""
    out = tmp_path_factory.mktemp("sweep_pool")
    return run_sweep(parse_sweep(SMALL), out, workers=2, progress=False)


def test_pool_sweep_writes_one_row_per_run_with_the_axes_and_figures(pooled):
    t = pq.read_table(pooled.parquet)
    assert t.num_rows == 4 and pooled.ran == 4 and pooled.skipped == 0
    cols = t.column_names
    assert cols[:4] == ["controller.kind", "seed", "run_id", "status"]
    for c in (
        "error",
        "wall_s",
        "settling_time_s",
        "rms_edge_error_m",
        "max_cable_tension_n",
        "events",
        "cables",
    ):
        assert c in cols
    rows = t.to_pylist()
    assert [(r["controller.kind"], r["seed"]) for r in rows] == [(r.axes["controller.kind"], r.axes["seed"])
                                                                 for r in pooled.spec.runs]  # fmt: skip
    assert {r["status"] for r in rows} == {"timeout"}
    assert all(
        r["error"] == "" and r["wall_s"] > 0 and r["sim_time_s"] == pytest.approx(DURATION) for r in rows
    )
    assert {r["controller"] for r in rows} == {"paper", "baseline"}
    assert isinstance(json.loads(rows[0]["cables"]), list)
    # the versions each run used, as its summary.json records them (the figures rest on pinned ones)
    import mujoco

    assert all(json.loads(r["versions"])["mujoco"] == mujoco.__version__ for r in rows)
    assert (pooled.out_dir / "summary.png").stat().st_size > 10_000


def test_pool_figures_equal_a_serial_sweep(pooled, tmp_path):
    serial = run_sweep(parse_sweep(SMALL), tmp_path, workers=1, progress=False)
    assert _figures(serial.rows) == _figures(pooled.rows)
    # and different seeds do differ (the comparison can fail)
    assert pooled.rows[0]["max_cable_tension_n"] != pooled.rows[1]["max_cable_tension_n"]


def test_a_resumed_sweep_runs_only_what_is_missing(pooled, tmp_path):
    out = tmp_path / "resume"
    out.mkdir()
    # a folder left by a killed sweep: three finished runs, then a torn line
    lines = (pooled.out_dir / "runs.jsonl").read_text().splitlines()
    (out / "runs.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:40])
    res = run_sweep(parse_sweep(SMALL), out, workers=1, progress=False)
    assert (res.ran, res.skipped) == (1, 3)
    assert _figures(res.rows) == _figures(pooled.rows)
    assert len(read_wal(out / "runs.jsonl")) == 4
    again = run_sweep(parse_sweep(SMALL), out, workers=1, progress=False)
    assert (again.ran, again.skipped) == (0, 4)


def test_a_run_that_raises_is_a_row_and_the_sweep_goes_on(tmp_path, cli):
    f = _write(
        tmp_path / "s.toml",
        'base = "single_lift"\n[overrides]\nduration_s = 1.0\n'
        '[grid]\n"obstacles[0].center_m" = [[12.0, 13.0, 7.5], [0.0, 0.0, 0.0]]\n',
    )
    r = cli("sweep", f, "--out", tmp_path / "out", "--workers", "1", "--mcap")
    assert r.code == 0, r.err
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert [x["status"] for x in rows] == ["timeout", "error"]
    assert rows[0]["error"] == "" and rows[1]["error"].startswith("PlanningError: start")
    assert rows[1]["settling_time_s"] is None
    assert (tmp_path / "out" / "runs" / rows[0]["run_id"] / "run.mcap").exists()
    assert "2 runs (2 run now, 0 found done): error 1, timeout 1" in r.out


def test_report_groups_by_the_grid_axes(pooled, capsys):
    assert report_main([str(pooled.out_dir), "--md"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("| controller.kind | runs | statuses |")
    assert [ln.split("|")[1].strip() for ln in lines[2:]] == ["paper", "baseline"]
    groups = summarize(pooled.rows, ["controller.kind"])
    assert [g["runs"] for g in groups] == [2, 2]
    assert all(g["success_rate"] == 0.0 for g in groups)  # 2 s is far from the goal


def test_recovery_needs_the_expected_status_and_every_event_recovered():
    ok = {"status": "timeout", "n_events": 2, "events_recovered": True, "settling_time_s": 3.0}
    assert recovered(ok)
    assert not recovered({**ok, "events_recovered": False})
    assert not recovered({**ok, "status": "cable_broken"})
    assert not recovered({**ok, "status": "timeout"}, expect=("reached_goal",))
    assert recovered({"status": "timeout", "n_events": 0, "settling_time_s": 3.0})
    assert not recovered({"status": "timeout", "n_events": 0, "settling_time_s": None})


def test_the_shipped_sweep_files_validate():
    root = Path(__file__).resolve().parent.parent / "sweeps"
    files = sorted(root.glob("*.toml"))
    assert files
    for f in files:
        assert load_sweep(f).runs


# ------------------------------------------------------------------------------------------- Ray


@pytest.mark.slow  # a local Ray cluster starts in ~20-50 s of CPU; the pool test covers the engine
def test_ray_gives_the_pool_figures(pooled, tmp_path):
    ray = pytest.importorskip("ray", reason="ray is not installed (pip install 'uuvtransport[ray]')")
    assert not ray.is_initialized()
    res = run_sweep(parse_sweep(SMALL), tmp_path, workers=2, ray="local", progress=False)
    assert not ray.is_initialized()  # the cluster it started is shut down
    assert _figures(res.rows) == _figures(pooled.rows)


def test_runs_whose_worker_died_run_again_on_resume(pooled, tmp_path):
    lines = (pooled.out_dir / "runs.jsonl").read_text().splitlines()
    dead = json.loads(lines[0]) | {"status": "failed", "error": "WorkerDied: killed", "summary": None}
    (tmp_path / "runs.jsonl").write_text("\n".join([json.dumps(dead), *lines[1:]]) + "\n")
    res = run_sweep(parse_sweep(SMALL), tmp_path, workers=1, progress=False, make_figure=False)
    assert (res.ran, res.skipped) == (1, 3)
    assert _figures(res.rows) == _figures(pooled.rows)


def _die_on_two(x: int) -> int:
    if x == 2:
        os._exit(3)  # a worker killed mid-item (out of memory, a crash in C)
    return x


def test_a_dead_worker_fails_its_items_without_ending_the_stream():
    got = dict(imap_unordered(_die_on_two, range(4), workers=2, on_error=lambda i, exc: exc, warm=False))
    assert sorted(got) == [0, 1, 2, 3]
    assert isinstance(got[2], WorkerDied)
    assert all(v == i or isinstance(v, WorkerDied) for i, v in got.items())
