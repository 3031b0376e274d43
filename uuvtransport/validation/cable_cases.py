"""Validation cases of the cables with mass (`cable.segments` > 0; docs/model.md, "Cables with mass").

`cases(sc, dt, fast)` returns rows of `validate`'s table (`Case`), for `validation.cases.run_cases` to add:

- catenary_sag: one segmented cable hanging in the scenario's water between two fixed anchors at equal
  height, span S = 0.8 L, settled: its mid-span sag against the analytic catenary of its wet weight per
  metre w = (μ − ρπd²/4)·g (L = 2a·sinh(S/2a), sag = a·(cosh(S/2a) − 1)), and the tension at an
  anchor (the force of the pin that holds the end node) against H·cosh(S/2a), H = w·a. The line is
  heavier than the shipped one (which floats) so that it settles in seconds; its stretch T·L/EA is
  added to L (the catenary of the stretched length: EA's strain is ~1e-4 here).
- cable_massless_limit: the payload hanging at rest on four segmented cables from fixed points at the
  formation's corners (validate's static_tension with cables with mass), the line's mass per metre
  scaled by 1e-2 and its diameter by √1e-2 (the same buoyancy ratio, a hundredth of the wet weight):
  the sum of the hook tensions' vertical components along the anchor-hook chords against
  payload.net_weight_n (the massless tendon's value), and the mean hook tension against the massless
  tendons' in the same geometry (simulated).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from uuvtransport.config.schema import Scenario
from uuvtransport.model import names
from uuvtransport.model.scene import GRAVITY, add_segmented_cable, place_cable
from uuvtransport.reference.cable import catenary
from uuvtransport.sim import cable_line
from uuvtransport.validation.setups import hang_payload, water_spec
from uuvtransport.validation.table import Case, row

__all__ = ["cases", "CATENARY_SEGMENTS", "CATENARY_MASS_PER_M_KG"]

CATENARY_SEGMENTS = 20
CATENARY_MASS_PER_M_KG = 0.1  # a wire-cored line (~8 kg/dm³ at 4 mm): 0.86 N/m wet
CATENARY_SPAN = 0.8  # S / L
MASSLESS_SCALE = 1e-2  # 1e-3 at the shipped dt: a period-2 wobble of the links (docs/model.md)


def _catenary_sag(sc: Scenario, dt: float, seconds: float) -> list[Case]:
    cab = dataclasses.replace(
        sc.cable, segments=CATENARY_SEGMENTS, mass_per_m_kg=CATENARY_MASS_PER_M_KG, breaks_on_overload=False
    )
    L, S = cab.length_m, CATENARY_SPAN * cab.length_m
    spec = water_spec(sc, dt)
    spec.worldbody.add_site(name="a", pos=[-S / 2, 0.0, 0.0])
    spec.worldbody.add_site(name="b", pos=[S / 2, 0.0, 0.0])
    add_segmented_cable(spec, "line", "line_tension", "a", "b", cab, sc.water.density_kg_m3)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    place_cable(model, data, "line", cab.segments, L)
    mujoco.mj_forward(model, data)
    step = cable_line.stepper(
        model, data, [cable_line.LineTerms(model, ["line"], cab, sc.water.density_kg_m3)]
    )
    for _ in range(int(round(seconds / dt))):
        step()
    # the cable's polyline (its nodes, anchor to anchor); its height at mid-span
    pts = np.array([data.xpos[model.body(names.cable_node("line", k)).id] for k in range(cab.segments + 1)])
    k = int(np.searchsorted(pts[:, 0], 0.0))
    f = (0.0 - pts[k - 1, 0]) / (pts[k, 0] - pts[k - 1, 0])
    sag = -(pts[k - 1, 2] + f * (pts[k, 2] - pts[k - 1, 2]))
    # the anchor's reaction: the force of the pin holding node n (the hook segment's tension and the end
    # node's half-segment weight, as a continuous line's support tension carries its whole weight)
    pin = model.equality(names.cable_node("line", cab.segments) + "/pin").id
    rows = (data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == pin)
    tension = float(np.linalg.norm(data.efc_force[rows]))
    w = (cab.mass_per_m_kg - sc.water.density_kg_m3 * math.pi * cab.diameter_m**2 / 4.0) * GRAVITY
    stretched = L * (1.0 + tension / cab.axial_stiffness_n)  # the line's strain T/EA (to ~1e-4 uniform)
    _, sag_exp, t_exp = catenary(stretched, S, w)
    return [
        row("catenary_sag", f"mid-span sag, m ({cab.segments} segments)", sag, sag_exp, 0.01, dt),
        row("catenary_sag", "tension at an anchor, N", tension, t_exp, 0.01, dt),
    ]


def _massless_limit(sc: Scenario, dt: float, seconds: float, segments: int) -> list[Case]:
    """Validate's static_tension with cables with mass, their mass per metre scaled by MASSLESS_SCALE and
    their diameter by its root (a line of the same material, its weight and buoyancy scaled alike):
    the tensions' vertical sum along the anchor-hook chords against payload.net_weight_n (what the
    massless tendon gives; a line with weight pulls the hook along its own sag, off the chord) and the
    mean hook tension against the massless tendons' in the same geometry, simulated."""
    light = dataclasses.replace(
        sc.cable,
        segments=segments,
        mass_per_m_kg=sc.cable.mass_per_m_kg * MASSLESS_SCALE,
        diameter_m=sc.cable.diameter_m * math.sqrt(MASSLESS_SCALE),
        breaks_on_overload=False,
    )
    vertical, tension = hang_payload(sc, dt, seconds, light)
    _, massless = hang_payload(sc, dt, seconds, dataclasses.replace(light, segments=0))
    what = f"({segments} segments, μ × {MASSLESS_SCALE:g})"
    return [
        row(
            "cable_massless_limit",
            f"sum of hook tensions along the chords (vertical), N {what}",
            vertical,
            sc.payload.net_weight_n,
            0.01,
            dt,
        ),
        row("cable_massless_limit", f"mean hook tension, N {what}", tension, massless, 0.01, dt),
    ]


def cases(sc: Scenario, dt: float, fast: bool) -> list[Case]:
    """The rows at timestep `dt` (fast: shorter settling)."""
    return _catenary_sag(sc, dt, 30.0 if fast else 60.0) + _massless_limit(sc, dt, 6.0 if fast else 12.0, 8)
