"""A dm_env environment on top of `Simulation`, built with dm_control (a named `Physics` and a `Task`).

    import uuvtransport.env
    env = uuvtransport.env.load("single_lift", duration_s=30.0)
    ts = env.reset()
    while not ts.last():
        ts = env.step(agent(ts.observation))     # τ̄: (4, 3) surge N, pitch N·m, yaw N·m

The agent replaces the formation controller: its action is applied over one control tick
(`1 / sim.control_rate_hz` s) through the vehicles' actuators; the planner, the cables, the
water and the scenario's faults act as in any run. The world is read by name through dm_control's
`physics.named` (e.g. `physics.named.data.site_xpos["payload/node"]`).

Reward (`formation_reward`, swappable with `load(..., reward=fn)`, fn(tick, scenario) -> float):
r = −Σ_ij e_ij² − 0.01 Σ_i ‖τ̄_i / τ̄_max‖², per control tick: keep the formation's edges at their
desired lengths (m) with little effort. An episode ends with the run: discount 0 when it ends in
a collision, a broken cable or divergence; 1 at the goal or the scenario's duration.
"""

from __future__ import annotations

import collections
import dataclasses
import os
from collections.abc import Callable
from typing import Any

# dm_control picks its GL backend when imported; off-screen EGL is the one a headless machine has
os.environ.setdefault("MUJOCO_GL", "egl")

import dm_env  # noqa: E402
import numpy as np  # noqa: E402
from dm_control import mujoco as dm_mujoco  # noqa: E402
from dm_control.mujoco import wrapper  # noqa: E402
from dm_control.rl import control  # noqa: E402
from dm_env import specs  # noqa: E402

from uuvtransport.config.schema import Scenario, load_scenario  # noqa: E402
from uuvtransport.control.interface import N_VEHICLES, Command, Measurement, Reference  # noqa: E402
from uuvtransport.model import names  # noqa: E402
from uuvtransport.sim.build import actuator_limits  # noqa: E402
from uuvtransport.sim.simulation import Simulation, Tick, check_tau_bar  # noqa: E402

__all__ = ["load", "UUVTransportTask", "TransportPhysics", "formation_reward"]

RewardFn = Callable[[Tick, Scenario], float]
_FAILURES = ("collision", "cable_broken", "diverged", "error")


def formation_reward(tick: Tick, sc: Scenario) -> float:
    """−Σ e_ij² (m²) − 0.01 Σ ‖τ̄/τ̄_max‖²: formation keeping at low effort, per control tick."""
    meas, ref = tick.measurement, tick.reference
    p = np.vstack([meas.hand_pos, meas.payload_pos])
    err = np.linalg.norm(p[ref.edges[:, 0]] - p[ref.edges[:, 1]], axis=1) - ref.d
    limits = actuator_limits(sc)
    u = tick.command.tau_bar / limits
    return float(-(err @ err) - 0.01 * float((u * u).sum()))


class _Passive:
    """The controller slot while an agent acts: commands nothing (the agent's τ̄ is applied instead)."""

    def reset(self, seed: int) -> None:
        pass

    def __call__(self, meas: Measurement, ref: Reference, dt: float) -> Command:
        return Command(tau_bar=np.zeros((N_VEHICLES, 3)), tau_hand=np.zeros((N_VEHICLES, 3)))


class TransportPhysics(dm_mujoco.Physics):
    """dm_control's Physics over a `Simulation`'s MuJoCo data: `step` advances one control tick."""

    sim: Simulation
    action: np.ndarray

    @classmethod
    def over(cls, sim: Simulation) -> TransportPhysics:
        assert sim.data is not None
        physics = cls(wrapper.MjData(sim.data))
        physics.sim = sim
        physics.action = np.zeros((N_VEHICLES, 3))
        return physics

    def rebind(self) -> None:
        """Point at the simulation's (new) data after `Simulation.reset` rebuilt the scene."""
        self._reload_from_data(wrapper.MjData(self.sim.data))

    def reset(self, keyframe_id: Any = None) -> None:
        # the simulation builds its own start state in `Task.initialize_episode`
        pass

    def after_reset(self) -> None:
        # dm_control's default forwards with actuation disabled; the cables are actuators (their law is
        # an actuator's bias), so that would read every cable slack at the first observation. The
        # simulation's World forwarded its data at the reset (with the cables on), and it alone writes
        # MuJoCo's data: nothing to do here.
        pass

    def step(self, nstep: int = 1) -> None:
        """One control tick with the agent's action (`nstep` is the tick's physics substeps)."""
        tick = self.sim.tick
        if tick is not None and not tick.done:
            self.sim.step(tau_bar=self.action)


class UUVTransportTask(control.Task):
    """What the agent is asked: the scenario's run with τ̄ from the agent, and a reward.

    Args:
        scenario: the validated scenario.
        reward: fn(tick, scenario) -> float (default `formation_reward`).
        random: a seed or `np.random.RandomState` for the episodes' seeds.
    """

    def __init__(
        self,
        scenario: Scenario,
        reward: RewardFn = formation_reward,
        random: int | np.random.RandomState | None = None,
    ) -> None:
        self.scenario = scenario
        self.reward_fn = reward
        self._random = random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)
        self.limits = actuator_limits(scenario)
        self._cables = [names.cable_sensor(i) for i in range(N_VEHICLES)]

    @property
    def random(self) -> np.random.RandomState:
        return self._random

    def initialize_episode(self, physics: TransportPhysics) -> None:
        physics.sim.reset(seed=int(self._random.randint(0, 2**31 - 1)))
        physics.rebind()

    def action_spec(self, physics: TransportPhysics) -> specs.BoundedArray:
        lim = np.broadcast_to(self.limits, (N_VEHICLES, 3))
        return specs.BoundedArray((N_VEHICLES, 3), np.float64, -lim, lim, name="tau_bar")

    def before_step(self, action: np.ndarray, physics: TransportPhysics) -> None:
        """Take the agent's τ̄: exactly the action spec's (4, 3) of real numbers, else ValueError with
        nothing changed (the episode steps on with a right action); a non-finite τ̄ ends the episode
        as `diverged` (discount 0)."""
        physics.action = check_tau_bar(action)

    def get_observation(self, physics: TransportPhysics) -> collections.OrderedDict[str, np.ndarray]:
        """Hand points (4, 3) m and their velocities m/s, pitch and heading (4,) rad, η (4, 3), the
        payload node (3,) m and velocity m/s, the waypoint (3,) m and its velocity m/s, the desired
        edge lengths (9,) m and the cable tensions (4,) N (read by name)."""
        tick = physics.sim.tick
        assert tick is not None
        m, ref = tick.measurement, tick.reference
        obs: collections.OrderedDict[str, np.ndarray] = collections.OrderedDict()
        obs["hand_pos"] = np.array(m.hand_pos)
        obs["hand_vel"] = np.array(m.hand_vel)
        obs["pitch"] = np.array(m.theta)
        obs["heading"] = np.array(m.phi)
        obs["eta"] = np.array(m.eta)
        obs["payload_pos"] = np.array(physics.named.data.site_xpos[names.PAYLOAD_NODE_SITE])
        obs["payload_vel"] = np.array(m.payload_vel)
        obs["waypoint"] = np.array(ref.waypoint)
        obs["waypoint_vel"] = np.array(ref.waypoint_vel)
        obs["desired_edge_length"] = np.array(ref.d)
        obs["tension"] = np.array(physics.named.data.sensordata[self._cables])
        return obs

    def get_reward(self, physics: TransportPhysics) -> float:
        tick = physics.sim.tick
        assert tick is not None
        if tick.index > 0:
            # the tick's command is the passive controller's zeros; the effort term is the agent's,
            # the τ̄ applied over the tick that led here (clipped to the limits, as the step applies it)
            lim = np.array(self.limits)
            applied = np.clip(physics.action, -lim, lim)
            tick = dataclasses.replace(tick, command=Command(tau_bar=applied, tau_hand=tick.command.tau_hand))
        return self.reward_fn(tick, self.scenario)

    def get_termination(self, physics: TransportPhysics) -> float | None:
        tick = physics.sim.tick
        if tick is None or not tick.done:
            return None
        return 0.0 if tick.status in _FAILURES else 1.0


def load(
    name_or_path: str = "single_lift",
    *,
    reward: RewardFn = formation_reward,
    random: int | np.random.RandomState | None = None,
    **overrides: Any,
) -> dm_env.Environment:
    """The dm_env environment of a scenario.

    Args:
        name_or_path: a shipped scenario's name or a scenario file.
        reward: fn(tick, scenario) -> float (default `formation_reward`).
        random: seeds the episodes (each reset draws a run seed from it).
        **overrides: scenario keys with dots spelt as double underscores or passed as a dict:
            `load("single_lift", duration_s=30.0, **{"controller.k_a": 14.0})`.

    Raises:
        uuvtransport.config.schema.ScenarioError: a bad scenario or override.
    """
    sc = load_scenario(name_or_path, overrides={k.replace("__", "."): v for k, v in overrides.items()})
    sim = Simulation(sc, controller=_Passive())
    sim.reset(sc.seed)
    physics = TransportPhysics.over(sim)
    task = UUVTransportTask(sc, reward=reward, random=random)
    return control.Environment(physics, task, time_limit=float("inf"), n_sub_steps=sc.substeps)
