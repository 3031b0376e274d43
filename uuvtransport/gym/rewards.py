"""The rewards of the Gymnasium and PettingZoo environments: the dm_env environment's, shared.

`formation_reward` is `uuvtransport.env.formation_reward` itself (−Σ_ij e_ij² − 0.01 Σ_i ‖τ̄_i/τ̄_max‖²
per control tick). `agent_rewards` splits that same sum over the four vehicles: the effort term goes
to the vehicle that spent it; an edge between two vehicles is shared half and half, an edge from a
vehicle to the payload node is that vehicle's alone. The split adds up to `formation_reward` exactly
(tests/test_gym.py holds it to the dm_env function on real ticks).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uuvtransport.config.schema import Scenario
from uuvtransport.control.interface import N_VEHICLES, PAYLOAD_NODE
from uuvtransport.env import formation_reward
from uuvtransport.sim.build import actuator_limits
from uuvtransport.sim.simulation import Tick

__all__ = ["formation_reward", "agent_rewards", "RewardFn", "AgentRewardFn", "EFFORT_WEIGHT"]

RewardFn = Callable[[Tick, Scenario], float]
AgentRewardFn = Callable[[Tick, Scenario], np.ndarray]
EFFORT_WEIGHT = 0.01  # formation_reward's weight of the normalised effort, per vehicle


def agent_rewards(tick: Tick, sc: Scenario) -> np.ndarray:
    """(4,) per-vehicle rewards whose sum is `formation_reward(tick, sc)`.

    r_i = −Σ_(i,j) w_ij e_ij² − 0.01 ‖τ̄_i / τ̄_max‖², with w_ij = ½ for an edge between two vehicles
    and 1 for the edge from vehicle i to the payload node; e_ij in m, τ̄ as the tick's command.
    """
    meas, ref = tick.measurement, tick.reference
    p = np.vstack([meas.hand_pos, meas.payload_pos])
    edges = ref.edges
    err = np.linalg.norm(p[edges[:, 0]] - p[edges[:, 1]], axis=1) - ref.d
    sq = err * err
    to_payload = (edges == PAYLOAD_NODE).any(axis=1)
    share = np.where(to_payload, 1.0, 0.5)
    r = np.zeros(N_VEHICLES)
    for col in (0, 1):
        v = edges[:, col]
        mine = v != PAYLOAD_NODE
        np.add.at(r, v[mine], -(share * sq)[mine])
    limits = actuator_limits(sc)
    u = tick.command.tau_bar / limits
    return r - EFFORT_WEIGHT * (u * u).sum(axis=1)
