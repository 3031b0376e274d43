"""The PettingZoo `ParallelEnv`: one agent per vehicle, acting at once each control tick.

    import uuvtransport.gym
    env = uuvtransport.gym.parallel_env("single_lift", duration_s=30.0)
    obs, infos = env.reset(seed=1)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)

Agents `uuv_1` … `uuv_4`. Each acts with its own τ̄_i, a (3,) `Box` within the actuator limits
(surge N, pitch N·m, yaw N·m), and sees what a vehicle of the rigidity graph knows (float64, SI):

    own state (11): hand point (3) m, its velocity (3) m/s, pitch, heading rad, η (3)
    own cable tension (1) N
    payload node relative to the hand point (3) m and its velocity (3) m/s
    waypoint relative to the payload node (3) m and its velocity (3) m/s
    per edge of the graph at this vehicle (`agent_edges`), in `formation.EDGES` order:
        the other end relative to the hand point (3) m, the desired length (1) m, the error (1) m,
        and with acoustic links on (`[comms]`) the age of the other end's news (1) s

Vehicles 1 and 3 have four edges (44 values, 48 with links), vehicles 2 and 4 three (39, 42).

With the sensing on (`uuvtransport.sensing`: `navigation.kind = "filter"`, `[comms]`, `[thrusters]`)
an agent sees what its vehicle knows, not the truth: its own row from its navigation filter, its
neighbours' and the payload's as its links last received them (`SensingTick.views[i]`, extrapolated
over their age; without links, the fleet's estimate), and its own tension as its load cell reads it
(the true tension where the scenario has no load cell). `state()` and the infos stay the truth.

Rewards: `agent_rewards`, whose sum is the dm_env environment's `formation_reward`. Every agent's
episode ends together, as the run does (see `uuvtransport.gym.core`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uuvtransport.config.schema import Scenario
from uuvtransport.control.interface import N_VEHICLES, Measurement
from uuvtransport.guidance.formation import EDGES
from uuvtransport.gym.core import Episode, scenario_of
from uuvtransport.gym.rewards import AgentRewardFn, agent_rewards
from uuvtransport.sim.simulation import Observer, Tick

__all__ = ["TransportParallelEnv", "AGENTS", "agent_edges"]

AGENTS = tuple(f"uuv_{i + 1}" for i in range(N_VEHICLES))
_SEED_RANGE = 2**31 - 1
_OWN = 11 + 1 + 6 + 6  # state, tension, payload, waypoint


def agent_edges(i: int) -> np.ndarray:
    """Indices into `formation.EDGES` of the edges at vehicle i (0-based), in that order."""
    return np.nonzero((EDGES == i).any(axis=1))[0]


class TransportParallelEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """A scenario as a PettingZoo ParallelEnv (see the module's docstring for the spaces).

    Args:
        scenario: a shipped scenario's name, a scenario file or a `Scenario`.
        reward: fn(tick, scenario) -> (4,) per-vehicle rewards (default `agent_rewards`).
        observers: watch the simulation (`uuvtransport.McapRecorder(DIR)` logs the episodes).
        **overrides: scenario keys, dots spelt as double underscores or passed as a dict.
    """

    metadata: dict[str, Any] = {"render_modes": [], "name": "uuvtransport_v0"}

    def __init__(
        self,
        scenario: str | Scenario = "single_lift",
        *,
        reward: AgentRewardFn = agent_rewards,
        observers: Sequence[Observer] = (),
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r}: this environment does not render")
        self.render_mode = None
        self.scenario = sc = scenario_of(scenario, overrides)
        self.reward_fn = reward
        self.episode = Episode(sc, observers)
        self.possible_agents = list(AGENTS)
        self.agents: list[str] = []
        self._edges = [agent_edges(i) for i in range(N_VEHICLES)]
        self._links = bool(sc.comms.enabled)  # each edge row gains its other end's age
        per_edge = 6 if self._links else 5
        lim = self.episode.limits.astype(np.float64)
        self._action_spaces = {a: spaces.Box(-lim, lim, dtype=np.float64) for a in AGENTS}
        self._observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, shape=(_OWN + per_edge * len(self._edges[i]),), dtype=np.float64)
            for i, a in enumerate(AGENTS)
        }
        self._rng = np.random.default_rng()

    @property
    def sim(self):  # noqa: ANN201 - the Simulation
        return self.episode.sim

    def observation_space(self, agent: str) -> spaces.Box:
        # the same object every call (PettingZoo asks for it)
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_spaces[agent]

    def _known(self, tick: Tick, i: int) -> tuple[Measurement, float]:
        """What vehicle i knows at this tick: its Measurement and its own cable tension, N."""
        st = tick.sensing
        if st is None:
            return tick.measurement, float(tick.tension[i])
        m = st.views[i] if st.views is not None else st.estimate
        cell = m.cable_tension
        return m, float(cell[i] if cell is not None else tick.tension[i])

    def _observe(self, tick: Tick) -> dict[str, np.ndarray]:
        ref = tick.reference
        out = {}
        for i, a in enumerate(AGENTS):
            m, tension = self._known(tick, i)
            nodes = np.vstack([m.hand_pos, m.payload_pos])
            own = np.concatenate([
                m.hand_pos[i], m.hand_vel[i], [m.theta[i], m.phi[i]], m.eta[i], [tension],
                m.payload_pos - m.hand_pos[i], m.payload_vel,
                ref.waypoint - m.payload_pos, ref.waypoint_vel,
            ])  # fmt: skip
            rows = []
            for e in self._edges[i]:
                other = EDGES[e, 1] if EDGES[e, 0] == i else EDGES[e, 0]
                err = float(np.linalg.norm(nodes[EDGES[e, 0]] - nodes[EDGES[e, 1]])) - ref.d[e]
                row = [nodes[other] - m.hand_pos[i], [ref.d[e], err]]
                if self._links:
                    assert tick.sensing is not None
                    row.append([tick.sensing.age[i, other]])
                rows.append(np.concatenate(row))
            out[a] = np.concatenate([own, *rows]).astype(np.float64)
        return out

    def _infos(self, tick: Tick) -> dict[str, dict[str, Any]]:
        info = self.episode.info(tick)
        return {a: dict(info) for a in self.agents}

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """A new episode. `reset(seed=s)` gives the same episode every time; without a seed the next
        run seed comes from the environment's generator (seeded by the last seed given)."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        tick = self.episode.reset(int(self._rng.integers(0, _SEED_RANGE)))
        self.agents = list(AGENTS)
        return self._observe(tick), self._infos(tick)

    def step(self, actions: dict[str, np.ndarray]) -> tuple[
        dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]
    ]:  # fmt: skip
        """One control tick with every live agent's τ̄_i (an agent left out commands zero)."""
        tau = np.zeros((N_VEHICLES, 3))
        for i, a in enumerate(AGENTS):
            if a in actions:
                tau[i] = np.asarray(actions[a], dtype=np.float64).reshape(3)
        tick, terminated, truncated = self.episode.step(tau)
        r = np.asarray(self.reward_fn(tick, self.scenario), dtype=np.float64).reshape(N_VEHICLES)
        live = list(self.agents)
        obs = self._observe(tick)
        obs = {a: obs[a] for a in live}
        rewards = {a: float(r[AGENTS.index(a)]) for a in live}
        terms = {a: terminated for a in live}
        truncs = {a: truncated for a in live}
        infos = self._infos(tick)
        if terminated or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def render(self) -> None:
        return None

    def close(self) -> None:
        self.episode.close()

    def state(self) -> np.ndarray:
        """The whole system's observation (the Gymnasium environment's flat (69,) vector)."""
        from uuvtransport.gym.core import observe

        if self.episode.tick is None:
            raise RuntimeError("call reset() first")
        return observe(self.episode.tick)
