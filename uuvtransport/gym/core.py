"""What the Gymnasium and the PettingZoo environments share: one `Simulation` stepped by an agent.

The agent's τ̄ replaces the formation controller for one control tick (`1 / sim.control_rate_hz`
s); the planner, the cables, the water and the scenario's faults act as in any run, as in the
dm_env environment (`uuvtransport.env`). An episode ends as the run does, and when a cable breaks:

- terminated: the goal is reached, a collision, a cable broken (at once, not at the duration),
  divergence or an error inside the loop;
- truncated: the scenario's duration (`timeout`) or a stop from outside (`interrupted`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uuvtransport.config.schema import Scenario, load_scenario
from uuvtransport.control.interface import N_VEHICLES, Command
from uuvtransport.env import _Passive
from uuvtransport.sim.build import actuator_limits
from uuvtransport.sim.simulation import Observer, Simulation, Tick

__all__ = ["Episode", "TERMINAL", "TRUNCATING", "OBS_FIELDS", "observe", "obs_size", "scenario_of"]

TERMINAL = ("reached_goal", "collision", "cable_broken", "diverged", "error")
TRUNCATING = ("timeout", "interrupted")

# the flat observation: the dm_env environment's fields, in its order (name, shape)
OBS_FIELDS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("hand_pos", (N_VEHICLES, 3)),  # m
    ("hand_vel", (N_VEHICLES, 3)),  # m/s
    ("pitch", (N_VEHICLES,)),  # rad
    ("heading", (N_VEHICLES,)),  # rad
    ("eta", (N_VEHICLES, 3)),  # surge m/s, pitch rate rad/s, yaw rate rad/s
    ("payload_pos", (3,)),  # m
    ("payload_vel", (3,)),  # m/s
    ("waypoint", (3,)),  # m
    ("waypoint_vel", (3,)),  # m/s
    ("desired_edge_length", (9,)),  # m
    ("tension", (N_VEHICLES,)),  # N
)


def obs_size() -> int:
    return sum(int(np.prod(s)) for _, s in OBS_FIELDS)


def observe(tick: Tick) -> np.ndarray:
    """The flat (69,) float64 observation of a tick, fields as `OBS_FIELDS` (SI units)."""
    m, ref = tick.measurement, tick.reference
    parts = (
        m.hand_pos, m.hand_vel, m.theta, m.phi, m.eta, m.payload_pos, m.payload_vel,
        ref.waypoint, ref.waypoint_vel, ref.d, tick.tension,
    )  # fmt: skip
    return np.concatenate([np.asarray(a, dtype=np.float64).ravel() for a in parts])


def unflatten(obs: np.ndarray) -> dict[str, np.ndarray]:
    """The flat observation as the dm_env environment's dict of arrays."""
    out, i = {}, 0
    for name, shape in OBS_FIELDS:
        n = int(np.prod(shape))
        out[name] = np.asarray(obs[i : i + n]).reshape(shape)
        i += n
    return out


def scenario_of(scenario: str | Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """A scenario from a shipped name, a path or a `Scenario`, with keyword overrides.

    Dots in a key may be spelt as double underscores (`controller__k_a=14.0`).
    """
    ov = {k.replace("__", "."): v for k, v in overrides.items()}
    if isinstance(scenario, Scenario):
        if not ov:
            return scenario
        from uuvtransport.config.schema import override

        return override(scenario, ov)
    return load_scenario(scenario, overrides=ov)


class Episode:
    """A `Simulation` with a passive controller, stepped by an agent's τ̄, with episode endings.

    Args:
        sc: the scenario.
        observers: watch the simulation (e.g. `uuvtransport.McapRecorder(out_dir)` logs each episode).
    """

    def __init__(self, sc: Scenario, observers: Sequence[Observer] = ()) -> None:
        self.scenario = sc
        self.sim = Simulation(sc, controller=_Passive(), observers=observers, trace=False)
        self.limits = actuator_limits(sc)
        self.tick: Tick | None = None

    def reset(self, seed: int) -> Tick:
        """A new episode: the run of this seed from t = 0 (the same seed, the same episode)."""
        self.tick = self.sim.reset(seed)
        return self.tick

    def step(self, tau_bar: np.ndarray) -> tuple[Tick, bool, bool]:
        """One control tick with τ̄ (4, 3); (the new tick with the applied τ̄ as its command,
        terminated, truncated).

        The tick's command is the τ̄ applied over the tick (clipped to the limits), so the effort
        term of the reward is the agent's own.

        Raises:
            RuntimeError: before `reset`, or after the episode ended.
        """
        if self.tick is None:
            raise RuntimeError("call reset() before step()")
        if self.tick.done:
            raise RuntimeError("the episode has ended; call reset() to start another")
        u = np.clip(np.asarray(tau_bar, dtype=np.float64).reshape(N_VEHICLES, 3), -self.limits, self.limits)
        tick = self.sim.step(tau_bar=u)
        tick = dataclasses.replace(tick, command=Command(tau_bar=u, tau_hand=tick.command.tau_hand))
        assert tick.world is not None
        if not tick.done and tick.world.broken.any():
            # a cable broke: the task as posed (tow the payload on four cables) has failed; the run
            # would go on to its duration, the episode ends here
            broken = [int(i) + 1 for i in np.nonzero(tick.world.broken)[0]]
            reason = f"cables {broken} broke at t = {tick.t:.3f} s"
            self.sim.stop(f"the episode ended: {reason}")
            tick = dataclasses.replace(tick, status="cable_broken", reason=reason, done=True)
        terminated = tick.done and tick.status in TERMINAL
        truncated = tick.done and not terminated
        self.tick = tick
        return tick, terminated, truncated

    @property
    def done(self) -> bool:
        return self.tick is not None and self.tick.done

    def info(self, tick: Tick) -> dict[str, Any]:
        return {
            "t": tick.t,
            "status": tick.status,
            "reason": tick.reason,
            "broken": tick.world.broken.copy() if tick.world is not None else self.sim.broken,
            "seed": self.sim.seed,
        }

    def close(self) -> None:
        if self.sim.tick is not None and not self.sim.done:
            self.sim.stop("the environment was closed")
