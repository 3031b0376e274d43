"""Physics checks against analytic values: the cases of `uuvtransport validate` (`validation.command`).

Each case simulates one quantity with MuJoCo and the project's own models (models/*.xml, the scene
builder) and compares it with a value computed independently, at the shipped timestep and at a
quarter of it. A case passes when its relative error is within its band; where the expected value
is 0 the error is absolute (in the quantity's unit). Rows marked "option off: must miss" repeat an
added-mass case without `water.added_mass` and pass when the error is OUTSIDE the band: they show that
the check can tell the difference.

Each family's expected value comes from outside the simulated path: a closed form, published data or
another code (docs/validation.md says, family by family, why it cannot share a bug with the simulation):

- added_mass_formula: the production added mass (`model.hydro`, Lamb §373 through Carlson's R_D)
  against MuJoCo's own compiled virtual mass (ρ · geom_fluid[6:12]), a second implementation.
- added_mass_step: a free hull / payload at rest, a step force (torque) along one body axis; the first
  step's acceleration against F / (M_kk + m_A,k), m_A from the readable oracle (`reference.hydro`).
- displacement: the upward force MuJoCo applies to each body of the shipped scene (its gravcomp)
  against ρ·g·V of the ellipsoid its collision geom is (4/3·π·abc from the compiled geom's size).
- righting_moment: a hull / the payload tilted 10° in roll or pitch: the moment about its centre of
  mass against −(ρgV − m_c·g)·h·sin θ, with V the geom's volume and h the buoyancy body's height.
- static_equilibrium: the shipped scene at its solved start (`sim.statics`, a closed-form statics model):
  MuJoCo's cable tensions against the solver's, and the payload's net force at rest against 0.
- drag_axial: a speed trial, constant surge thrust on a free neutral hull: the steady speed's drag
  coefficient on the frontal area against Hoerner's streamlined-body formula on the frontal area
  C_f·[3 l/d + 4.5 (d/l)^½ + 21 (d/l)²] (ITTC C_f at the trial's Reynolds number), plus the stated
  appendage allowance; band ±30 %.
- drag_crossflow: a constant sway force: the steady sway speed's drag coefficient on the hull's
  planform against Hoerner's 1.2 for a cylinder in crossflow below the drag crisis; band ±30 %.
- yaw_damping: a spinning hull coasting down: its quadratic yaw damping from the decay against strip
  theory's closed form for the ellipsoid, ½ρ·1.2·(8/15)·a⁴·b; band ±30 %.
- kirchhoff_coast: a tumbling hull coasting in an ideal fluid (drag and lift off): its body-frame
  velocities after 3 s against an independent integration of Kirchhoff's equations (scipy DOP853),
  and its kinetic energy (body and fluid) against the start's: the moving-state check of the added
  mass's velocity terms, which every from-rest case leaves at zero. MuJoCo's integrators are first
  order: the error is 3.4 % (energy 1.0 %) at the shipped step and 0.9 % (0.26 %) at a quarter.
- coefficient_method: `model.hydro.body_of_revolution` applied to the REMUS 100 hull and fins as
  Prestero (2001) gives them (`validation.remus`), against his published coefficients.
- snatch_peak: a vehicle's and the payload's masses parting at 1 m/s on a slack cable (no water, no
  gravity): the peak tension against `reference.cable.snatch_peak`, the clamped Kelvin–Voigt closed form.
- pendulum: the payload swinging on two cables at its centre of mass, no drag: the period against
  2π·√((m + m_A,x)·ℓ/W); repeated with added mass off (must miss).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from uuvtransport.config.schema import Scenario, load_scenario, trimmed_masses
from uuvtransport.model import hydro, names
from uuvtransport.model.scene import GRAVITY, add_cable, build_scene
from uuvtransport.reference.cable import snatch_peak
from uuvtransport.reference.hydro import added_mass
from uuvtransport.sim.build import hanging_problem, initial_state
from uuvtransport.sim.physics import HydroStep
from uuvtransport.sim.statics import solve_hanging
from uuvtransport.validation import cable_cases, remus
from uuvtransport.validation.setups import (
    BODIES,
    free_body,
    trimmed_hull,
    water_spec,
    with_dt,
)
from uuvtransport.validation.table import AXES, Case, row

__all__ = ["Case", "TRIAL_S", "run_cases"]

TRIAL_S = 30.0  # s: the speed trials' length (steady to < 0.1 % at 1.1 N, the slowest)


def _hydro(kind: str, sc: Scenario) -> hydro.Hydrodynamics:
    return hydro.vehicle_coefficients(sc) if kind == "hull" else hydro.payload_coefficients(sc)


def _step_response(kind: str, sc: Scenario, dt: float, on: bool, n_steps: int = 1) -> list[Case]:
    """The first step's acceleration under a step force or torque per body axis.

    One step: from rest the drag is nil and the body upright, so the righting moment of the buoyancy
    (the child body 0.05 m above the centre: ~5 N·m/rad on the hull) has not yet acted.
    """
    rows = []
    model, bid, gid = free_body(kind, sc, dt)
    terms = added_mass(model.geom_size[gid], sc.water.density_kg_m3)
    force = 10.0 if kind == "hull" else 30.0
    torque = 0.01 if kind == "hull" else 0.1
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    h = _hydro(kind, sc)
    lift = h.fin_lift[None, :]
    step = HydroStep(
        model, [bid], h.quadratic_drag[None, :], terms[None, :] if on else None, [gid], lift
    ).step
    for k in range(6):
        mujoco.mj_resetData(model, data)
        load = np.zeros(6)
        load[k] = force if k < 3 else torque
        data.xfrc_applied[bid, :3] = load[:3]  # world frame; the body starts aligned with it
        data.xfrc_applied[bid, 3:] = load[3:]
        for _ in range(n_steps):
            step(model, data)
        acc = data.qvel[k] / (n_steps * dt)  # the free joint: linear dofs world, angular dofs body
        exp = load[k] / (full[k, k] + terms[k])
        unit = "m/s²" if k < 3 else "rad/s²"
        if on:
            rows.append(row(f"added_mass_step {kind} {AXES[k]}", f"acceleration, {unit}", acc, exp, 0.01, dt))
        elif terms[k] > 0.02 * full[k, k]:  # the control rows: only where the added mass is visible
            rows.append(
                row(
                    f"added_mass_step {kind} {AXES[k]} (option off: must miss)",
                    f"acceleration, {unit}",
                    acc,
                    exp,
                    0.01,
                    dt,
                    miss=True,
                )
            )
    return rows


def _formula(sc: Scenario) -> list[Case]:
    """The production added mass against MuJoCo's compiled virtual mass of the same geom."""
    rows = []
    for kind in BODIES:
        model, _, gid = free_body(kind, sc, sc.sim.timestep_s)
        ours = hydro.lamb_added_mass(model.geom_size[gid], sc.water.density_kg_m3)
        theirs = sc.water.density_kg_m3 * model.geom_fluid[gid, 6:12]
        for k in range(6):
            unit = "kg" if k < 3 else "kg·m²"
            rows.append(
                row(
                    f"added_mass_formula {kind} {AXES[k]}",
                    f"added mass, {unit}",
                    ours[k],
                    theirs[k],
                    1e-6,
                    0.0,
                )
            )
    return rows


def _ellipsoid_weight(model: mujoco.MjModel, geom: int, density: float) -> float:
    """ρ·g·V of an ellipsoid geom, from its compiled size: the displacement the shape sets."""
    a, b, c = (float(v) for v in model.geom_size[geom])
    return density * GRAVITY * 4.0 / 3.0 * math.pi * a * b * c


def _displacement(sc: Scenario, dt: float) -> list[Case]:
    """Each body's buoyancy in the shipped scene (the upward gravcomp force MuJoCo applies to the body
    and its jointless buoyancy child) against ρgV of its collision ellipsoid."""
    sc = with_dt(sc, dt)
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    model = scene.model
    rho = sc.water.density_kg_m3
    rows = []
    for i, body in enumerate([*scene.vehicle_bodies.tolist(), int(scene.payload_body)]):
        lift = 0.0
        for b in range(model.nbody):  # the body and the bodies welded to it (no joint of their own)
            if b == body or (model.body_parentid[b] == body and model.body_jntnum[b] == 0):
                lift += float(model.body_gravcomp[b] * model.body_mass[b]) * GRAVITY
        name = f"vehicle {i + 1}" if i < names.N_VEHICLES else "payload"
        exp = _ellipsoid_weight(model, int(scene.collision_geoms[i]), rho)
        rows.append(row(f"displacement {name}", "buoyancy against ρgV of the hull, N", lift, exp, 0.01, dt))
    return rows


def _righting(sc: Scenario, dt: float) -> list[Case]:
    """A hull (payload) at rest, tilted 10° about one axis: the restoring moment about its centre of
    mass (M·q̈ on the rotational dof) against −(ρgV − m_c·g)·h·sin θ, with V the volume of its collision
    ellipsoid (from the compiled geom) and h, m_c the buoyancy body's height and mass."""
    rows = []
    tilt = math.radians(10.0)
    for kind, net_up in (("hull", sc.vehicle.net_buoyancy_n), ("payload", -sc.payload.net_weight_n)):
        model, bid, gid = free_body(kind, sc, dt, net_up)
        kid = model.body("b/buoyancy").id
        h = float(model.body_pos[kid][2])
        lift = _ellipsoid_weight(model, gid, sc.water.density_kg_m3) - float(model.body_mass[kid]) * GRAVITY
        for k in (3, 4):  # roll, pitch (yaw has no restoring moment)
            data = mujoco.MjData(model)
            axis = np.zeros(3)
            axis[k - 3] = 1.0
            mujoco.mju_axisAngle2Quat(data.qpos[3:7], axis, tilt)
            mujoco.mj_forward(model, data)
            f = np.zeros(model.nv)
            mujoco.mj_mulM(model, data, f, data.qacc)
            exp = -lift * h * math.sin(tilt)
            rows.append(
                row(f"righting_moment {kind} {AXES[k]}", "restoring moment at 10°, N·m", f[k], exp, 1e-3, dt)
            )
    return rows


def _static_equilibrium(sc: Scenario, dt: float) -> list[Case]:
    """The shipped scene at its solved start: MuJoCo's cable tensions against the statics solver's
    (`sim.statics`, which knows nothing of MuJoCo), and the payload's net force at rest against 0."""
    sc = with_dt(sc, dt)
    init = initial_state(sc, np.random.default_rng(sc.seed))
    sol = solve_hanging(hanging_problem(sc, init.hand))
    scene = build_scene(sc, init)
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    rows = [
        row(
            f"static_equilibrium cable {i + 1}",
            "tension at the solved start, N",
            data.sensordata[scene.cable_sensors[i]],
            sol.tension[i],
            1e-6,
            dt,
        )
        for i in range(names.N_VEHICLES)
    ]
    f = np.zeros(model.nv)
    mujoco.mj_mulM(model, data, f, data.qacc)
    d = int(scene.payload_dof)
    rows.append(
        row(
            "static_equilibrium payload",
            "net force at rest, N",
            float(np.linalg.norm(f[d : d + 3])),
            0.0,
            1e-6,
            dt,
        )
    )
    return rows


def _trial(kind: str, sc: Scenario, dt: float, load: np.ndarray, seconds: float, ideal: bool = False):
    """A free neutral hull from rest under a constant body-frame load (6,) [N, N·m] for `seconds`, with
    the shipped physics step (drag, fin lift, added mass). Returns (model, data, body id)."""
    model, bid, gid = free_body(kind, sc, dt, ideal=ideal)
    h = _hydro(kind, sc)
    step = HydroStep(
        model, [bid], h.quadratic_drag[None, :], h.added_mass[None, :], [gid], h.fin_lift[None, :]
    ).step
    data = mujoco.MjData(model)
    for _ in range(int(round(seconds / dt))):
        rot = data.xmat[bid].reshape(3, 3)
        data.xfrc_applied[bid, :3] = rot @ load[:3]
        data.xfrc_applied[bid, 3:] = rot @ load[3:]
        step(model, data)
    return model, data, bid


def _drag_axial(sc: Scenario, dt: float, seconds: float) -> list[Case]:
    """Speed trials: a constant surge thrust until steady; the drag coefficient 2F/(ρ·A_f·u²) on the
    frontal area against Hoerner's streamlined-body formula on the frontal area at the trial's Reynolds
    number, with the stated appendage allowance."""
    rows = []
    rho, nu = sc.water.density_kg_m3, sc.water.viscosity_pa_s / sc.water.density_kg_m3
    for force in (1.1, 5.0):
        model, data, bid = _trial("hull", sc, dt, np.array([force, 0, 0, 0, 0, 0]), seconds)
        a, b, _ = (float(v) for v in model.geom_size[model.geom("b/hull").id])
        u = float(data.qvel[0])
        area = math.pi * b * b
        cd_sim = 2.0 * force / (rho * area * u * u)
        fineness = a / b
        cf = 0.075 / (math.log10(u * 2.0 * a / nu) - 2.0) ** 2  # ITTC-1957
        hoerner = cf * (3.0 * fineness + 4.5 / math.sqrt(fineness) + 21.0 / fineness**2)
        exp = hoerner * (1.0 + sc.vehicle.appendage_drag_fraction)
        rows.append(
            row(
                f"drag_axial hull at {force:g} N",
                f"axial C_D on the frontal area at {u:.2f} m/s",
                cd_sim,
                exp,
                0.3,
                dt,
            )
        )
    return rows


def _drag_crossflow(sc: Scenario, dt: float, seconds: float) -> list[Case]:
    """A constant sway force until steady: the drag coefficient 2F/(ρ·A_p·v²) on the hull's planform
    π·a·b against Hoerner's 1.2 for a circular cylinder in crossflow below the drag crisis."""
    force = 5.0
    model, data, bid = _trial("hull", sc, dt, np.array([0, force, 0, 0, 0, 0]), seconds)
    a, b, _ = (float(v) for v in model.geom_size[model.geom("b/hull").id])
    v = float(np.linalg.norm(data.qvel[:3]))
    cd = 2.0 * force / (sc.water.density_kg_m3 * math.pi * a * b * v * v)
    return [row("drag_crossflow hull", f"crossflow C_d on the planform at {v:.2f} m/s", cd, 1.2, 0.3, dt)]


def _yaw_damping(sc: Scenario, dt: float, seconds: float) -> list[Case]:
    """A hull spun up to 1 rad/s in yaw, coasting: (J) ṙ = −N·r|r| gives r(t) = r0 / (1 + N·r0·t/J), so
    N = J·(r0/r(T) − 1)/(r0·T), with J its yaw inertia plus Lamb's added inertia; against strip theory's
    closed form for the ellipsoid, ½ρ·C_d·∫2R|x|³dx = ½ρ·1.2·(8/15)·a⁴·b."""
    model, bid, gid = free_body("hull", sc, dt)
    h = _hydro("hull", sc)
    step = HydroStep(
        model, [bid], h.quadratic_drag[None, :], h.added_mass[None, :], [gid], h.fin_lift[None, :]
    ).step
    data = mujoco.MjData(model)
    r0 = 1.0
    data.qvel[5] = r0
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)  # the rigid body's (the step adds the added mass to data.M)
    for _ in range(int(round(seconds / dt))):
        step(model, data)
    a, b, _ = (float(v) for v in model.geom_size[gid])
    inertia = full[5, 5] + added_mass(model.geom_size[gid], sc.water.density_kg_m3)[5]
    n_sim = inertia * (r0 / float(data.qvel[5]) - 1.0) / (r0 * data.time)
    exp = 0.5 * sc.water.density_kg_m3 * 1.2 * 8.0 / 15.0 * a**4 * b
    return [row("yaw_damping hull", "quadratic yaw damping N_r|r|, kg·m²", n_sim, exp, 0.3, dt)]


def _kirchhoff(sc: Scenario, dt: float, seconds: float) -> list[Case]:
    """A hull tumbling in an ideal fluid (no drag, no lift, no gravity) against Kirchhoff's equations in
    the body frame, P = M v, L = J ω: Ṗ = P × ω, L̇ = L × ω + P × v, integrated by scipy's DOP853 with
    M, J the compiled rigid-body mass and inertia plus Lamb's added mass (`reference.hydro`)."""
    from scipy.integrate import solve_ivp

    model, bid, gid = free_body("hull", sc, dt, gravity=False, ideal=True)
    terms = added_mass(model.geom_size[gid], sc.water.density_kg_m3)
    step = HydroStep(model, [bid], np.zeros((1, 6)), terms[None, :], [gid]).step
    data = mujoco.MjData(model)
    v0, w0 = np.array([0.6, 0.15, -0.1]), np.array([0.3, 0.4, -0.2])
    data.qvel[:3], data.qvel[3:6] = v0, w0  # at rest the body frame is the world's
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    m = np.diag(full)[:3] + terms[:3]
    j = np.diag(full)[3:6] + terms[3:]
    n = int(round(seconds / dt))
    for _ in range(n):
        step(model, data)
    rot = data.xmat[bid].reshape(3, 3)
    v_sim, w_sim = rot.T @ data.qvel[:3], data.qvel[3:6].copy()

    def kirchhoff(_t: float, y: np.ndarray) -> np.ndarray:
        v, w = y[:3], y[3:]
        p, ell = m * v, j * w
        return np.concatenate([np.cross(p, w) / m, (np.cross(ell, w) + np.cross(p, v)) / j])

    ref = solve_ivp(
        kirchhoff, (0.0, n * dt), np.concatenate([v0, w0]), method="DOP853", rtol=1e-12, atol=1e-14
    )
    y = ref.y[:, -1]
    err_state = float(np.linalg.norm(np.concatenate([v_sim, w_sim]) - y))
    energy0 = 0.5 * float(v0 @ (m * v0) + w0 @ (j * w0))
    energy = 0.5 * float(v_sim @ (m * v_sim) + w_sim @ (j * w_sim))
    scale = float(np.linalg.norm(y))
    return [
        row(
            "kirchhoff_coast hull",
            f"body-frame (v, ω) after {n * dt:.0f} s, |·|",
            scale + err_state,
            scale,
            0.05,
            dt,
        ),
        row(
            "kirchhoff_coast hull",
            f"kinetic energy (body and fluid) after {n * dt:.0f} s, J",
            energy,
            energy0,
            0.02,
            dt,
        ),
    ]


def _coefficient_method() -> list[Case]:
    """`model.hydro.body_of_revolution` on the REMUS 100 hull and fins (`validation.remus`, Prestero 2001)
    against his published coefficients (magnitudes: his signs are the force's)."""
    h = hydro.body_of_revolution(
        remus.profile(),
        density=remus.DENSITY,
        viscosity=remus.VISCOSITY,
        speed=remus.SPEED,
        crossflow_cd=remus.CROSSFLOW_CD,
        fins=(remus.FINS,),
    )
    rows = []
    for name, value, unit, (field, k), band, _why in remus.PUBLISHED:
        ours = float(getattr(h, field)[k])
        rows.append(
            row(f"coefficient_method REMUS {name}", f"|coefficient|, {unit}", ours, abs(value), band, 0.0)
        )
    return rows


def _snatch(sc: Scenario, dt: float) -> list[Case]:
    """A vehicle's mass and the payload's on one slack cable, parting at 1 m/s: no water, no gravity."""
    spec = water_spec(sc, dt)
    spec.option.density = spec.option.viscosity = 0.0
    spec.option.gravity = [0.0, 0.0, 0.0]
    masses, v0, slack = trimmed_masses(sc), 1.0, 0.05
    x = (0.0, sc.cable.length_m - slack)
    for name, m, xi in zip("ab", masses, x, strict=True):
        body = spec.worldbody.add_body(name=name, pos=[xi, 0.0, 0.0], mass=m, inertia=[m * 0.01] * 3)
        body.add_freejoint(name=name)
        body.add_site(name=name)
    add_cable(spec, "cable", "tension", ("a", "b"), sc.cable)
    model = spec.compile()
    data = mujoco.MjData(model)
    # equal and opposite momenta: the centre of mass stays put and the parting speed is v0
    data.qvel[0] = -v0 * masses[1] / sum(masses)
    data.qvel[6] = v0 * masses[0] / sum(masses)
    peak = 0.0
    for _ in range(int(round((slack / v0 + 0.5) / dt))):
        mujoco.mj_step(model, data)
        peak = max(peak, float(data.sensordata[0]))
    c = sc.cable
    exp = snatch_peak(*masses, c.axial_stiffness_n, c.axial_damping_ns, c.length_m, v0)
    return [row("snatch_peak two bodies", f"peak tension at {v0:g} m/s, N", peak, exp, 0.05, dt)]


def _pendulum(sc: Scenario, dt: float, on: bool) -> list[Case]:
    """The payload swinging on two cables from anchors at (0, ±h, 0), cables at its centre of mass.

    Small swings across the anchor line: a pendulum of length ℓ (the hook's depth below the anchors,
    cables stretched by the static tension) under the net weight W, mass m + m_A,x:
    P = 2π·√((m + m_A,x)·ℓ / W). No drag (density 0 in the fluid model): the added mass comes from
    `water.added_mass`'s terms, the buoyancy from gravcomp, so the period isolates the inertia.
    """
    spec = water_spec(sc, dt)
    spec.option.density = spec.option.viscosity = 0.0
    w = sc.payload.net_weight_n
    hull = trimmed_hull("payload", sc, -w)
    hull.add_site(name="centre", pos=[0.0, 0.0, 0.0])
    h, length = sc.formation.side_m / 2.0, sc.cable.length_m
    cos = math.sqrt(length**2 - h * h) / length
    stretch = w / (2.0 * cos) * length / sc.cable.axial_stiffness_n  # T·L/EA per cable
    depth = math.sqrt((length + stretch) ** 2 - h * h)
    for i, y in enumerate((h, -h)):
        spec.worldbody.add_site(name=f"anchor{i}", pos=[0.0, y, 0.0])
    body = spec.worldbody.add_frame().attach_body(hull, "b/", "")
    body.pos = [0.0, 0.0, -depth]
    body.add_freejoint(name="free")
    for i in range(2):
        add_cable(spec, f"cable{i}", f"t{i}", (f"anchor{i}", "b/centre"), sc.cable)
    model = spec.compile()
    bid, gid = model.body("b/payload").id, model.geom("b/hull").id
    terms = added_mass(model.geom_size[gid], sc.water.density_kg_m3)
    step = HydroStep(model, [bid], np.zeros((1, 6)), terms[None, :] if on else None, [gid]).step
    data = mujoco.MjData(model)
    data.qvel[0] = 0.02  # m/s: a swing of a few centimetres, θ ~ 1°
    exp = 2.0 * math.pi * math.sqrt((float(model.body_subtreemass[bid]) + terms[0]) * depth / w)
    xs = np.empty(int(round(3.2 * exp / dt)))
    for k in range(xs.size):
        step(model, data)
        xs[k] = data.qpos[0]
    up = np.nonzero((xs[:-1] < 0.0) & (xs[1:] >= 0.0))[0]  # upward zero crossings, interpolated
    tc = (up + xs[up] / (xs[up] - xs[up + 1])) * dt
    period = float(np.mean(np.diff(tc))) if tc.size > 1 else math.nan
    label = "pendulum payload on two cables" + ("" if on else " (option off: must miss)")
    return [row(label, "swing period, s", period, exp, 0.01, dt, miss=not on)]


def run_cases(fast: bool = False, scenario: str = "single_lift") -> tuple[list[Case], dict[str, list[float]]]:
    """Every case at the shipped timestep and at a quarter of it (fast: the shipped timestep only,
    shorter settling). Returns (rows, {"hull": (6,), "payload": (6,)} added mass)."""
    sc = load_scenario(scenario)
    dt0 = sc.sim.timestep_s
    rows = _formula(sc) + _coefficient_method()
    for dt in (dt0,) if fast else (dt0, dt0 / 4.0):
        for kind in BODIES:
            rows += _step_response(kind, sc, dt, on=True)
            rows += _step_response(kind, sc, dt, on=False)
        rows += _displacement(sc, dt)
        rows += _righting(sc, dt)
        rows += _static_equilibrium(sc, dt)
        rows += _drag_axial(sc, dt, TRIAL_S)
        rows += _drag_crossflow(sc, dt, TRIAL_S)
        rows += _yaw_damping(sc, dt, 5.0)
        rows += _kirchhoff(sc, dt, 3.0)
        rows += _snatch(sc, dt)
        rows += _pendulum(sc, dt, on=True) + _pendulum(sc, dt, on=False)
    for dt in (dt0,) if fast else (dt0, dt0 / 4.0):
        rows += cable_cases.cases(sc, dt, fast)
    terms = {}
    for kind in BODIES:
        model, _, gid = free_body(kind, sc, dt0)
        terms[kind] = added_mass(model.geom_size[gid], sc.water.density_kg_m3).tolist()
    return rows, terms
