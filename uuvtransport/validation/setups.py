"""The validation cases' shared set-ups: an empty world with the scenario's water, the shipped hulls
ballasted as the scene builder ballasts them, and the payload hanging on four cables.

Public, so that each family of cases (`validation.cases`, `validation.cable_cases`) builds on the
same set-ups without reaching into another's private names.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from uuvtransport.config.schema import CableConfig, Scenario
from uuvtransport.fleet import HULL_VOLUME_M3, PAYLOAD_VOLUME_M3
from uuvtransport.model import names
from uuvtransport.model.scene import GRAVITY, add_cable, add_segmented_cable, place_cable, trim_body
from uuvtransport.paths import resource_path

__all__ = ["BODIES", "VOLUMES", "free_body", "hang_payload", "trimmed_hull", "water_spec", "with_dt"]

BODIES = {"hull": (names.VEHICLE_FILE, "uuv"), "payload": (names.PAYLOAD_FILES["single"], "payload")}
VOLUMES = {"hull": HULL_VOLUME_M3, "payload": PAYLOAD_VOLUME_M3}


def water_spec(sc: Scenario, dt: float) -> mujoco.MjSpec:
    """An empty world with the scenario's water, gravity and the shipped integrator at step dt."""
    spec = mujoco.MjSpec()
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.density = sc.water.density_kg_m3
    spec.option.viscosity = sc.water.viscosity_pa_s
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    return spec


def trimmed_hull(kind: str, sc: Scenario, net_up_n: float) -> mujoco.MjsBody:
    """The shipped model's body (`kind`: hull, payload), ballasted as the scene builder ballasts it
    (`trim_body`) so that it displaces ρgV and is `net_up_n` N buoyant."""
    file, body_name = BODIES[kind]
    child = mujoco.MjSpec.from_file(str(resource_path("models", file)))
    rho = sc.water.density_kg_m3
    mass = rho * VOLUMES[kind] - net_up_n / GRAVITY
    return trim_body(child, body_name, mass, VOLUMES[kind], rho)


def free_body(
    kind: str, sc: Scenario, dt: float, net_up_n: float = 0.0, gravity: bool = True, ideal: bool = False
) -> tuple[mujoco.MjModel, int, int]:
    """A model with one hull (`kind`: hull, payload) on a free joint in the scenario's water, ballasted
    to `net_up_n` N of net buoyancy as the scene builder does. `ideal`: an ideal fluid (no viscosity, the
    hull's lift coefficients 0: MuJoCo keeps only its Munk terms). Returns (model, body id, hull geom id).
    """
    body_name = BODIES[kind][1]
    spec = water_spec(sc, dt)
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    hull = trimmed_hull(kind, sc, net_up_n)
    body = spec.worldbody.add_frame().attach_body(hull, "b/", "")
    body.add_freejoint(name="free")
    if ideal:
        spec.option.viscosity = 0.0
        spec.geom("b/hull").fluid_coefs = [0.0] * 5
    model = spec.compile()
    bid = model.body("b/" + body_name).id
    gid = model.geom("b/hull").id
    return model, bid, gid


def hang_payload(sc: Scenario, dt: float, seconds: float, cab: CableConfig) -> tuple[float, float]:
    """The payload hanging at rest on four cables `cab` (segments 0: tendons) from fixed points at the
    formation square's corners. Returns (sum of the hook tensions' components along the anchor-hook
    chords, vertical, N; mean hook tension, N)."""
    spec = water_spec(sc, dt)
    hull = trimmed_hull("payload", sc, -sc.payload.net_weight_n)
    h = sc.formation.side_m / 2.0
    length = cab.length_m
    drop = math.sqrt(length**2 - 2 * h * h)  # hook below the anchors when the cables are just taut
    corners = [(sx * h, sy * h, 0.0) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    for i, c in enumerate(corners):
        spec.worldbody.add_site(name=f"anchor{i}", pos=list(c))
    body = spec.worldbody.add_frame().attach_body(hull, "b/", "")
    body.pos = [0.0, 0.0, -drop - 0.2]  # the hook 0.2 m above the centre
    body.add_freejoint(name="free")
    for i in range(len(corners)):
        if cab.segments:
            add_segmented_cable(spec, f"c{i}", f"t{i}", f"anchor{i}", "b/hook", cab, sc.water.density_kg_m3)
        else:
            add_cable(spec, f"c{i}", f"t{i}", (f"anchor{i}", "b/hook"), cab)
    model = spec.compile()
    data = mujoco.MjData(model)
    if cab.segments:
        mujoco.mj_kinematics(model, data)
        for i in range(4):
            place_cable(model, data, f"c{i}", cab.segments, length)
    mujoco.mj_forward(model, data)
    step = lambda: mujoco.mj_step(model, data)  # noqa: E731
    if cab.segments:  # the line's drag, added mass and implicit stiffness (sim/cable_line.py)
        from uuvtransport.sim import cable_line

        terms = cable_line.LineTerms(model, [f"c{i}" for i in range(4)], cab, sc.water.density_kg_m3)
        step = cable_line.stepper(model, data, [terms])
    for _ in range(int(round(seconds / dt))):
        step()
    hook = data.site_xpos[model.site("b/hook").id]
    vertical = 0.0
    for i in range(4):
        anchor = data.site_xpos[model.site(f"anchor{i}").id]
        vertical += data.sensordata[i] * (anchor - hook)[2] / np.linalg.norm(anchor - hook)
    return float(vertical), float(np.mean(data.sensordata[:4]))


def with_dt(sc: Scenario, dt: float) -> Scenario:
    return dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, timestep_s=dt))
