"""Same seed, same bytes (issue 27, item 7): the wall-clock figures live in summary.json, not in the
MCAP log, so two runs of one scenario with one seed and one command line write identical run.mcap
files; and a replay of a log that holds only the state topic prints no RerunWarning.

Why the checks are independent: the comparison is of the files' raw bytes (nothing decoded by the
project's reader), and the log's summary record is read with the standard `mcap` reader.
"""

from __future__ import annotations

import json
import warnings

import numpy as np

from uuvtransport.io.log import WALL_CLOCK_FIELDS


def test_two_runs_with_the_same_seed_write_byte_identical_logs(tmp_path, cli):
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        # the same command line (it is recorded in the log), run from two folders
        r = cli("run", "single_lift", "--duration", "1.5", "--seed", "4", "--out", "o", cwd=tmp_path / name)
        assert r.code == 0, r.err
    a, b = (tmp_path / n / "o" / "run.mcap" for n in ("a", "b"))
    assert a.read_bytes() == b.read_bytes()
    # the wall-clock figures are in summary.json only; the log's summary record is the rest of it
    from mcap.reader import make_reader

    with open(a, "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    logged = json.loads(meta["summary"]["json"])
    summary = json.loads((tmp_path / "a" / "o" / "summary.json").read_text())
    assert all(k in summary for k in WALL_CLOCK_FIELDS) and not any(k in logged for k in WALL_CLOCK_FIELDS)
    assert logged == {k: v for k, v in summary.items() if k not in WALL_CLOCK_FIELDS}


def test_two_runs_with_sensing_on_write_byte_identical_logs(tmp_path, cli):
    """Every part of the sensing on (realistic_single_lift): its noise, dropouts, losses and the filter
    are seeded from the run's seed, so its channels are the same bytes run to run too."""
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        r = cli("run", "realistic_single_lift", "--duration", "1.5", "--out", "o", cwd=tmp_path / name)
        assert r.code == 0, r.err
    a, b = (tmp_path / n / "o" / "run.mcap" for n in ("a", "b"))
    assert a.read_bytes() == b.read_bytes()
    assert b"/uuvtransport/navigation" in a.read_bytes() and b"/uuvtransport/links" in a.read_bytes()


def test_replay_of_a_state_only_log_prints_no_rerun_warning(tmp_path, cli):
    from uuvtransport.config.schema import load_scenario, scenario_to_toml
    from uuvtransport.io.log import RunLog

    sc = load_scenario("single_lift")
    log = tmp_path / "state_only.mcap"
    z = np.zeros
    with RunLog(
        log, {}, scenario_to_toml(sc), ["uuv_1", "uuv_2", "uuv_3", "uuv_4", "payload", "waypoint"]
    ) as w:
        for i in range(5):
            w.state(
                0.1 * i, hand=z((4, 3)), body=z((4, 3)), payload=z(3), payload_velocity=z(3), waypoint=z(3),
                waypoint_velocity=z(3), hand_velocity=z((4, 3)), pitch=z(4), heading=z(4), roll=z(4),
                payload_swing_deg=0.0, current=z(3),
            )  # fmt: skip
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = cli("replay", log, "--save", tmp_path / "r.rrd")
    assert r.code == 0 and r.err == "", r.err
    assert not [w for w in caught if "Rerun" in type(w.message).__name__ or "rerun" in str(w.filename)]
    assert (tmp_path / "r.rrd").stat().st_size > 0
