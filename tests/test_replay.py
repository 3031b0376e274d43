"""Replay: a run's log becomes a Rerun recording that the rerun CLI verifies and that loads back."""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uuvtransport.io.log import read_run
from uuvtransport.viz.replay import TIMELINE, record_scene, replay, site_world, tension_colors

DURATION_S = 4.0


@pytest.fixture(scope="module")
def mcap(single_lift, short_run) -> Path:
    # the paper's law, so that the ϕ̂, ‖Ŵ‖ and disturbance panels have data (single_lift's own: the run
    # is shared with tests/test_run.py)
    sc = dataclasses.replace(
        single_lift, controller=dataclasses.replace(single_lift.controller, kind="paper_tuned")
    )
    return short_run(sc, duration=DURATION_S).mcap


@pytest.fixture(scope="module")
def rrd(mcap, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("replay_rrd") / "sub" / "run.rrd"
    assert replay(mcap, save=path) == path
    return path


def _rerun_cli() -> str | None:
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else shutil.which("rerun")


def test_saved_rrd_passes_rerun_verify(rrd):
    cli = _rerun_cli()
    if cli is None:
        pytest.skip("the rerun CLI (shipped with rerun-sdk) is not installed")
    res = subprocess.run([cli, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr


def test_saved_rrd_loads_back_with_scene_plots_and_blueprint(rrd, mcap):
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1
    rows: dict[str, int] = {}
    timelines: set[str] = set()
    for chunk in reader.stream().collect().stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
        timelines |= set(chunk.timeline_names)
    assert timelines == {TIMELINE}
    T = len(read_run(mcap).t)
    for i in range(1, 5):
        assert rows[f"/world/uuv_{i}"] == T  # one pose per logged tick
        assert f"/world/uuv_{i}/hull" in rows
        assert f"/plots/tension/cable_{i}" in rows
        assert f"/plots/tau_bar/yaw/uuv_{i}" in rows
        assert f"/plots/w_hat_norm/uuv_{i}" in rows
    for name in ("sphere", "cylinder", "cone", "box"):
        assert f"/world/obstacles/{name}/surface" in rows
    for path in (
        "/world/payload",
        "/world/payload/hull",
        "/world/cables",
        "/world/formation",
        "/world/path/planned",
        "/world/path/payload_trail",
        "/plots/edge_error/e_12",
        "/plots/edge_error/e_1P",
        "/plots/phi_hat/phi_12",
        "/plots/disturbance/x/uuv_1/estimate",
        "/events",
    ):
        assert path in rows, path
    assert rows["/world/cables"] == T


def test_hulls_use_the_compiled_model_sizes(rrd):
    from rerun.chunk import RrdReader

    for chunk in RrdReader(rrd).stream().collect().stream():
        if chunk.entity_path == "/world/uuv_1/hull":
            batch = chunk.to_record_batch()
            col = next(c for c in batch.schema.names if c.endswith("half_sizes"))
            sizes = np.array(batch.column(col).to_pylist()[0])
            np.testing.assert_allclose(sizes, [[0.40, 0.08, 0.08]], rtol=1e-6)
            return
    pytest.fail("no vehicle hull in the recording")


def test_cable_ends_follow_logged_poses(mcap):
    # the tow site sits on the hand point: rebuilding it from the body pose checks the quaternion order
    record = read_run(mcap)
    _, scene = record_scene(record, mcap)
    for i, s in enumerate(scene.tow_sites):
        np.testing.assert_allclose(
            site_world(scene, s, record.body[:, i], record.body_quat[:, i]), record.hand[:, i], atol=1e-9
        )
    node = site_world(scene, scene.node_site, record.payload_body, record.payload_quat)
    np.testing.assert_allclose(node, record.payload, atol=1e-9)


def test_tension_colors_mark_slack_and_broken():
    c = tension_colors(
        np.array([0.0, 10.0, 20.0, 5.0]),
        np.array([True, True, False, True]),
        np.array([False, False, False, True]),
        10.0,
    )
    assert c.shape == (4, 4) and c.dtype == np.uint8
    assert tuple(c[2, :3]) == (150, 150, 150)  # slack: grey
    assert tuple(c[3, :3]) == (230, 0, 0)  # broken: red
    assert c[1, 0] > c[0, 0] and c[1, 2] < c[0, 2]  # more tension: redder, less blue


def test_replay_needs_a_sink(mcap):
    with pytest.raises(ValueError, match="nothing to do"):
        replay(mcap)
