"""Your own formation controller in a uuvtransport run.

A controller is any object with `reset(seed)` and `__call__(measurement, reference, dt) -> Command`
(`uuvtransport.control.interface.Controller`). This one is a plain PD law on each vehicle's hand
point towards its slot in the desired shape around the payload node, turned into the vehicles'
inputs τ̄ by the hand-point transform; compare it with the paper's adaptive NN law:

    python examples/custom_controller.py [--duration 60]
"""

from __future__ import annotations

import argparse

import numpy as np

from uuvtransport import Simulation, load_scenario
from uuvtransport.control.interface import (
    N_VEHICLES,
    Command,
    Measurement,
    Reference,
    tau_bar_from_hand_force,
)


class SlotPD:
    """τ = kp (slot − H) + kd (v_slot − Ḣ) per hand point H (N), slots = payload node + desired shape."""

    def __init__(self, kp: float = 30.0, kd: float = 20.0, limits=(40.0, 15.0, 10.0), L: float = 0.5) -> None:
        self.kp, self.kd, self.limits, self.L = kp, kd, np.asarray(limits), L

    def reset(self, seed: int) -> None:
        pass  # no state

    def __call__(self, meas: Measurement, ref: Reference, dt: float) -> Command:
        slots = meas.payload_pos + ref.shape[:N_VEHICLES]
        tau = self.kp * (slots - meas.hand_pos) + self.kd * (meas.payload_vel - meas.hand_vel)
        tau_bar = np.clip(
            tau_bar_from_hand_force(tau, meas.theta, meas.phi, self.L), -self.limits, self.limits
        )
        return Command(tau_bar=tau_bar, tau_hand=tau)


def main(argv: list[str] | None = None) -> dict[str, dict]:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    sc = load_scenario("single_lift", overrides={"duration_s": args.duration})
    out = {}
    for name, ctrl in (("SlotPD", SlotPD()), ("paper_tuned", None)):
        s = Simulation(sc, controller=ctrl).run(seed=args.seed).summary
        out[name] = s.to_dict()
        print(
            f"{s.controller:>8}: {s.status}, RMS edge error {s.rms_edge_error_m:.3f} m, "
            f"max tension {s.max_cable_tension_n:.0f} N, goal distance {s.final_goal_distance_m:.1f} m"
        )
    return out


if __name__ == "__main__":
    main()
