"""The planner and scaler as the run uses them: every paper scenario plans to its goal, dense shrinks."""

from __future__ import annotations

import numpy as np
import pytest

from uuvtransport.cli import main
from uuvtransport.config.schema import load_scenario, parse_scenario
from uuvtransport.guidance.iff import PlanningError
from uuvtransport.io.log import read_run
from uuvtransport.sim.build import make_planner as Guidance  # a scenario -> its Guidance
from uuvtransport.sim.build import plan_offline, planner_obstacle
from uuvtransport.sim.loop import run

PAPER = ["single_lift", "double_lift", "dense_disturbance", "dynamic_obstacles"]


@pytest.mark.parametrize("name", PAPER)
def test_paper_scenarios_plan_to_their_goal_clear_of_obstacles(name):
    sc = load_scenario(name)
    path, scales, shapes = plan_offline(sc)
    assert path.status == "reached_goal", path.reason
    assert np.isfinite(path.points).all()
    obstacles = [planner_obstacle(o) for o in sc.obstacles]
    for o in obstacles:
        # the payload node's path stays outside every real obstacle by the margin
        gam = np.array([o.gamma(p, t) for p, t in zip(path.points[::10], path.times[::10], strict=True)])
        assert gam.min() > 1.0, o.name
    assert (scales >= sc.formation.scale_min - 1e-12).all() and (scales <= 1.0).all()
    assert np.abs(np.diff(scales)).max() <= sc.formation.scale_rate_max / sc.sim.control_rate_hz + 1e-12


def test_dense_case_shrinks_to_pass_and_grows_back():
    sc = load_scenario("dense_disturbance")
    path, scales, _ = plan_offline(sc)
    assert scales.min() < 0.8
    first_small = int(np.argmax(scales < 0.8))
    assert scales[0] == 1.0 and scales[-1] == pytest.approx(1.0)  # full size at start and end
    # the shrinking happens at the gate between the two tall cylinders
    gate = np.array([20.0, 20.0])
    assert np.linalg.norm(path.points[first_small, :2] - gate) < 8.0


def test_paths_bend_around_obstacles():
    sc = load_scenario("single_lift")
    path, _, _ = plan_offline(sc)
    start, goal = np.asarray(sc.planner.start_m), np.asarray(sc.planner.goal_m)
    u = (goal - start) / np.linalg.norm(goal - start)
    off = path.points - start - np.outer((path.points - start) @ u, u)
    assert np.linalg.norm(off, axis=1).max() > 3.0  # not the straight line


def test_start_inside_an_obstacle_is_refused(tmp_path):
    data = {
        "obstacles": [{"name": "rock", "shape": "sphere", "center_m": [0.0, 0.0, 0.0], "size_m": [2, 2, 2]}]
    }
    with pytest.raises(PlanningError, match="rock"):
        Guidance(parse_scenario(data, "x.toml"))
    bad = tmp_path / "inside.toml"
    bad.write_text(
        "[[obstacles]]\nname = 'rock'\nshape = 'sphere'\n"
        "center_m = [0.0, 0.0, 0.0]\nsize_m = [2.0, 2.0, 2.0]\n"
    )
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_plan_command_draws_the_figure(tmp_path):
    out = tmp_path / "plan.png"
    assert main(["plan", "dense_disturbance", "-o", str(out)]) == 0
    assert out.stat().st_size > 20_000


def test_run_logs_formation_scale_and_moving_obstacles(tmp_path):
    sc = load_scenario("dynamic_obstacles")
    r = run(sc, tmp_path, duration=3.0, progress=False)
    rec = read_run(r.mcap_path)
    assert rec.error.shape == (len(rec.t), 9) and (rec.scale > 0).all()
    assert np.allclose(rec.actual - rec.desired, rec.error)
    k = rec.obstacle_names.index("mover_circle")
    c = rec.obstacle_center[:, k]
    # the paper's circling obstacle: velocity (-0.5 sin 0.1t, 0.5 cos 0.1t, 0)
    v = rec.obstacle_velocity[:, k]
    np.testing.assert_allclose(v[:, 0], -0.5 * np.sin(0.1 * rec.t), atol=1e-9)
    np.testing.assert_allclose(v[:, 1], 0.5 * np.cos(0.1 * rec.t), atol=1e-9)
    assert np.linalg.norm(c[-1] - c[0]) > 1.0
    # the waypoint starts at the start and moves towards the goal
    assert np.allclose(rec.waypoint[0], sc.planner.start_m)
    assert np.linalg.norm(rec.waypoint_velocity[5:], axis=1).min() > 0.05
