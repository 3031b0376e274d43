"""The Gymnasium and PettingZoo environments (uuvtransport.gym, the `rl` extra).

Conformance is judged by the libraries' own checkers (`gymnasium.utils.env_checker.check_env` on
every registered id, `pettingzoo.test.parallel_api_test`), not by ours. The rewards are held to the
dm_env environment's `formation_reward`, a separate function; the observations to MuJoCo's data read
by name (another path than the Measurement the environment reads); the endings to the scenario
file's own numbers (its event time, its duration, a goal distance computed here).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import uuvtransport.gym as ug  # noqa: E402
from uuvtransport.env import formation_reward  # noqa: E402
from uuvtransport.guidance.formation import EDGES  # noqa: E402
from uuvtransport.gym.core import OBS_FIELDS, obs_size, unflatten  # noqa: E402
from uuvtransport.gym.parallel import AGENTS, agent_edges  # noqa: E402
from uuvtransport.gym.rewards import agent_rewards  # noqa: E402
from uuvtransport.model import names  # noqa: E402

# the checker's advice for unbounded observations: positions and velocities have no physical bound
_INF_BOUNDS = ("minimum value is -infinity", "maximum value is infinity")


def test_one_id_per_shipped_scenario():
    from uuvtransport.paths import shipped_scenarios

    shipped = shipped_scenarios()
    assert "uuvtransport/SingleLift-v0" in gym.registry and "uuvtransport/DoubleLift-v0" in gym.registry
    for name in shipped:
        assert ug.ENV_IDS[ug.env_id(name)] == name
    assert set(ug.ENV_IDS) == {ug.env_id(n) for n in shipped} | {"uuvtransport/Scenario-v0"}


@pytest.mark.parametrize("env_id", sorted(ug.ENV_IDS))
def test_check_env_passes_on_every_registered_id(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, duration_s=0.5)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    other = [str(w.message) for w in caught if not any(s in str(w.message) for s in _INF_BOUNDS)]
    assert other == []
    env.close()


def test_parallel_api_test_passes():
    from pettingzoo.test import parallel_api_test

    parallel_api_test(ug.parallel_env("single_lift", duration_s=0.5), num_cycles=50)


def test_with_links_each_agent_sees_what_its_links_received():
    """With the realistic sensing an agent's edge rows are its own view, not the truth: the other
    ends' positions it was sent, each as old as the link made it. Independent of the env's code: the
    ages are bounded below by the link's latency plus a packet's airtime from the scenario's
    [comms] keys, and the positions differ from the truth the simulation logs."""
    from pettingzoo.test import parallel_api_test

    par = ug.parallel_env("realistic_single_lift", duration_s=6.0)
    parallel_api_test(ug.parallel_env("realistic_single_lift", duration_s=0.5), num_cycles=10)
    obs, _ = par.reset(seed=3)
    assert par.observation_space("uuv_1").shape == (24 + 6 * 4,)
    assert par.observation_space("uuv_2").shape == (24 + 6 * 3,)
    comms = par.scenario.comms
    floor = comms.latency_s + 8 * comms.packet_bytes / comms.bitrate_bps
    for _ in range(100):  # 5 s: every link has delivered
        obs, *_ = par.step({a: np.zeros(3) for a in par.agents})
    tick = par.episode.tick
    for i, ag in enumerate(AGENTS):
        rows = obs[ag][24:].reshape(-1, 6)
        ages = rows[:, 5]
        others = [int(e) for e in EDGES[agent_edges(i)].ravel() if e != i]
        vehicle_ends = [k for k, o in enumerate(others) if o < 4]
        assert (ages[vehicle_ends] >= floor - 1e-9).all(), (ag, ages, floor)
        np.testing.assert_allclose(np.linalg.norm(rows[:, :3], axis=1) - rows[:, 3], rows[:, 4], atol=1e-12)
        truth = np.vstack([tick.measurement.hand_pos, tick.measurement.payload_pos])
        seen = rows[:, :3] + obs[ag][:3]
        assert not np.allclose(seen, truth[others], atol=1e-6)
    par.close()


def test_spaces_are_the_actuator_limits(single_lift):
    env = ug.make("single_lift", duration_s=0.5)
    lim = np.array(
        [single_lift.vehicle.max_surge_n, single_lift.vehicle.max_pitch_nm, single_lift.vehicle.max_yaw_nm]
    )
    assert env.action_space.shape == (4, 3)
    np.testing.assert_array_equal(env.action_space.high, np.broadcast_to(lim, (4, 3)))
    np.testing.assert_array_equal(env.action_space.low, -np.broadcast_to(lim, (4, 3)))
    assert env.observation_space.shape == (obs_size(),) == (69,)
    par = ug.parallel_env("single_lift", duration_s=0.5)
    for i, a in enumerate(AGENTS):
        np.testing.assert_array_equal(par.action_space(a).high, lim)
        assert par.observation_space(a).shape == (24 + 5 * len(agent_edges(i)),)
    # the rigidity graph: vehicles 1 and 3 carry the diagonal, so four edges; 2 and 4 three
    assert [len(agent_edges(i)) for i in range(4)] == [4, 3, 4, 3]


def test_observation_is_the_world_read_by_name():
    env = ug.make("single_lift", duration_s=1.0)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs, *_ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
    o = unflatten(obs)
    assert [n for n, _ in OBS_FIELDS] == list(o)
    d = env.sim.data
    np.testing.assert_allclose(o["payload_pos"], d.site(names.PAYLOAD_NODE_SITE).xpos, atol=1e-12)
    tension = [d.sensor(names.cable_sensor(i)).data[0] for i in range(4)]
    np.testing.assert_allclose(o["tension"], tension, atol=1e-12)


def test_same_seed_same_episode_other_seed_another():
    def rollout(seed):
        env = ug.make("single_lift", duration_s=1.0)
        obs, _ = env.reset(seed=seed)
        out = [obs.tobytes()]
        a = np.zeros((4, 3))
        a[:, 0] = 20.0
        for _ in range(10):
            obs, r, *_ = env.step(a)
            out.append(obs.tobytes() + np.float64(r).tobytes())
        return out

    assert rollout(5) == rollout(5)
    assert rollout(5)[0] != rollout(6)[0]


def test_team_reward_is_the_dm_env_reward_of_the_applied_action():
    """Σ_i agent_rewards = uuvtransport.env.formation_reward, the gym reward is that function, and its
    effort term is the τ̄ the agent applied (clipped), computed here from the action."""
    env = ug.make("single_lift", duration_s=1.0)
    env.reset(seed=2)
    lim = env.action_space.high
    rng = np.random.default_rng(1)
    for _ in range(8):
        a = rng.uniform(-2 * lim, 2 * lim)  # half of it beyond the limits: clipped
        _, r, *_ = env.step(a)
        tick = env.episode.tick
        np.testing.assert_array_equal(tick.command.tau_bar, np.clip(a, -lim, lim))
        assert r == pytest.approx(formation_reward(tick, env.scenario), rel=1e-12)
        assert float(agent_rewards(tick, env.scenario).sum()) == pytest.approx(r, rel=1e-12, abs=1e-12)
        # the effort part, by hand: 0.01 Σ ‖u/τ̄max‖²
        m, ref = tick.measurement, tick.reference
        p = np.vstack([m.hand_pos, m.payload_pos])
        e = np.linalg.norm(p[EDGES[:, 0]] - p[EDGES[:, 1]], axis=1) - ref.d
        u = np.clip(a, -lim, lim) / lim
        assert r == pytest.approx(-(e @ e) - 0.01 * (u * u).sum(), rel=1e-12)


def test_parallel_env_steps_as_the_gymnasium_env_does():
    env = ug.make("single_lift", duration_s=1.0)
    par = ug.parallel_env("single_lift", duration_s=1.0)
    obs, _ = env.reset(seed=9)
    pobs, _ = par.reset(seed=9)
    np.testing.assert_array_equal(par.state(), obs)
    rng = np.random.default_rng(4)
    for _ in range(6):
        a = rng.uniform(env.action_space.low, env.action_space.high)
        obs, r, *_ = env.step(a)
        pobs, prew, *_ = par.step({ag: a[i] for i, ag in enumerate(AGENTS)})
        np.testing.assert_array_equal(par.state(), obs)
        assert sum(prew.values()) == pytest.approx(r, rel=1e-12)
    # an agent's edge rows: the other end relative to it, whose length less the desired is the error
    for ag in AGENTS:
        rows = pobs[ag][24:].reshape(-1, 5)
        np.testing.assert_allclose(np.linalg.norm(rows[:, :3], axis=1) - rows[:, 3], rows[:, 4], atol=1e-12)


def test_duration_truncates():
    env = ug.make("single_lift", duration_s=0.5)
    env.reset(seed=1)
    n = math.ceil(0.5 / env.sim.dt - 1e-9)
    for k in range(n):
        _, _, terminated, truncated, info = env.step(np.zeros((4, 3)))
        assert (terminated, truncated) == ((False, True) if k == n - 1 else (False, False))
    assert info["status"] == "timeout" and info["t"] == pytest.approx(0.5)


def test_cable_break_terminates_at_the_event():
    # the regression case's cable 2 breaks by event; moved to 0.5 s here
    env = ug.make("regression/cable_break_single", duration_s=2.0, **{"events[0].time_s": 0.5})
    env.reset(seed=1)
    for _ in range(40):
        _, _, terminated, truncated, info = env.step(np.zeros((4, 3)))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["status"] == "cable_broken" and info["t"] == pytest.approx(0.5)
    assert info["broken"].tolist() == [False, True, False, False]
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.zeros((4, 3)))


def test_goal_terminates():
    goal = np.array([2.0, 2.0, 0.0])
    ov = {"planner.goal_m": goal.tolist(), "duration_s": 5.0}
    obs, _ = ug.make("single_lift", **ov).reset(seed=0)
    d0 = float(np.linalg.norm(unflatten(obs)["payload_pos"] - goal))
    tol = d0 - 0.05  # reached once the payload has come 5 cm nearer
    env = ug.make("single_lift", **ov, **{"planner.goal_tolerance_m": tol})
    obs, _ = env.reset(seed=0)
    a = np.zeros((4, 3))
    a[:, 0] = env.action_space.high[:, 0]
    for _ in range(100):
        obs, _, terminated, truncated, info = env.step(a)
        dist = float(np.linalg.norm(unflatten(obs)["payload_pos"] - goal))
        if terminated or truncated:
            break
        assert dist > tol
    assert terminated and not truncated and info["status"] == "reached_goal"
    assert dist <= tol


def test_bad_override_is_a_scenario_error():
    from uuvtransport.config.schema import ScenarioError

    with pytest.raises(ScenarioError, match="duration_s"):
        gym.make("uuvtransport/SingleLift-v0", duration_s=-1.0)
