"""Physics of the compiled scene, checked against what the model implies analytically."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from uuvtransport.config.schema import load_scenario, parse_scenario
from uuvtransport.model import names
from uuvtransport.model.scene import build_scene, build_spec, yaw_pitch_quat
from uuvtransport.paths import resource_path
from uuvtransport.sim.build import initial_state

SHIPPED = sorted(p.stem for p in resource_path("scenarios").glob("*.toml"))


def _scene(overrides: dict | None = None, seed: int = 0):
    sc = parse_scenario(overrides or {}, "test.toml")
    init = initial_state(sc, np.random.default_rng(seed))
    scene = build_scene(sc, init)
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.model.key("start").id)
    mujoco.mj_forward(scene.model, data)
    return sc, scene, data


def _slacken(scene) -> None:
    """Switch the cable law off: the vehicles move free of the payload."""
    scene.model.actuator_biasprm[scene.cable_actuators] = 0.0


def _vehicle_dofs(scene, i: int) -> slice:
    return slice(scene.vehicle_dof[i], scene.vehicle_dof[i] + 6)


def test_vehicle_net_buoyancy_matches_design():
    sc, scene, data = _scene({"vehicle": {"net_buoyancy_n": 3.0}})
    _slacken(scene)
    data.qvel[:] = 0
    mujoco.mj_forward(scene.model, data)
    m = scene.model
    for i in range(4):
        total_mass = m.body_subtreemass[scene.vehicle_bodies[i]]
        az = data.qacc[scene.vehicle_dof[i] + 2]
        assert az * total_mass == pytest.approx(3.0, rel=1e-6)
    # the payload's net weight is what the scenario says
    pm = m.body_subtreemass[scene.payload_body]
    assert data.qacc[scene.payload_dof + 2] * pm == pytest.approx(-sc.payload.net_weight_n, rel=1e-6)


def test_gravcomp_is_allocated_in_the_compiled_model():
    # mujoco-notes.md: without a nonzero gravcomp in the XML, setting it later does nothing
    _, scene, _ = _scene()
    assert scene.model.ngravcomp >= 5
    assert scene.model.body_gravcomp[scene.vehicle_bodies].max() == 0.0  # weight is carried by the child


def test_rolled_vehicle_rights_itself():
    sc, scene, data = _scene({"vehicle": {"net_buoyancy_n": 0.0}})
    _slacken(scene)
    m = scene.model
    adr = scene.vehicle_qpos[0]
    heading = 0.3
    q = yaw_pitch_quat(heading, 0.0)
    roll = np.array([math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0, 0.0])  # 30° about body x
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, q, roll)
    data.qpos[adr + 3 : adr + 7] = out
    data.qvel[:] = 0
    mujoco.mj_forward(m, data)

    def roll_deg() -> float:
        xmat = data.xmat[scene.vehicle_bodies[0]].reshape(3, 3)
        return math.degrees(math.atan2(xmat[2, 1], xmat[2, 2]))

    assert roll_deg() == pytest.approx(30.0, abs=0.01)
    mujoco.mj_step(m, data, nstep=int(20 / m.opt.timestep))
    assert abs(roll_deg()) < 3.0


def _ellipsoid_drag_coeffs(model: mujoco.MjModel, geom: int) -> tuple[float, float]:
    """Quadratic and linear drag along the hull's long axis implied by MuJoCo's ellipsoid model.

    f_D = ρ [C_blunt A_proj + C_slender (A_max − A_proj)] |v| v with A_proj = π r_y r_z; viscous
    f_V = 6π r_D β v with r_D = (r_x + r_y + r_z)/3 (MuJoCo docs, "Fluid forces"). A_max is
    π r_max r_mid as MuJoCo's engine_passive.c computes it (the docs page writes 4π r_max r_min,
    which the engine does not use; measured: the docs' value misses the terminal speed by 46 %).
    """
    rx, ry, rz = model.geom_size[geom]
    c_blunt, c_slender = model.geom_fluid[geom, 1], model.geom_fluid[geom, 2]
    rho, beta = model.opt.density, model.opt.viscosity
    a_proj = math.pi * ry * rz
    r_sorted = sorted((rx, ry, rz))
    a_max = math.pi * r_sorted[2] * r_sorted[1]
    k2 = rho * (c_blunt * a_proj + c_slender * (a_max - a_proj))
    k1 = 6 * math.pi * (rx + ry + rz) / 3 * beta
    return k2, k1


def test_terminal_speed_matches_model_drag():
    sc, scene, data = _scene({"vehicle": {"net_buoyancy_n": 0.0}})
    _slacken(scene)
    m = scene.model
    thrust = 10.0
    i = 0
    adr = scene.vehicle_qpos[i]
    data.qpos[adr + 3 : adr + 7] = yaw_pitch_quat(0.0, 0.0)
    data.qvel[:] = 0
    data.ctrl[scene.actuators[i, 0]] = thrust
    mujoco.mj_forward(m, data)
    mujoco.mj_step(m, data, nstep=int(60 / m.opt.timestep))
    v = data.qvel[scene.vehicle_dof[i]]
    k2, k1 = _ellipsoid_drag_coeffs(m, m.geom(names.vehicle_geom(i)).id)
    v_expected = (-k1 + math.sqrt(k1**2 + 4 * k2 * thrust)) / (2 * k2)
    assert v == pytest.approx(v_expected, rel=0.01)
    assert abs(data.qvel[scene.vehicle_dof[i] + 1]) < 0.01 * v  # no sideways drift


def _held_vehicles_spec(sc, init):
    """The scene with the vehicles welded where the start keyframe puts them (no free joints)."""
    spec = build_spec(sc, init)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    mujoco.mj_forward(model, data)
    for i in range(4):
        body = spec.body(names.vehicle_body(i))
        bid = model.body(names.vehicle_body(i)).id
        body.pos = data.xpos[bid].tolist()
        body.quat = data.xquat[bid].tolist()
        spec.delete(spec.joint(names.vehicle_joint(i)))
    spec.delete(spec.key("start"))
    return spec


@pytest.mark.parametrize("variant", ["single", "double"])
def test_hanging_payload_tensions_carry_its_net_weight(variant):
    sc = parse_scenario(
        {"payload": {"variant": variant, "net_weight_n": 20.0}, "vehicle": {"initial_offset_m": 0.0}},
        "test.toml",
    )
    init = initial_state(sc, np.random.default_rng(0))
    spec = _held_vehicles_spec(sc, init)
    model = spec.compile()
    data = mujoco.MjData(model)
    pj = model.joint(names.PAYLOAD_JOINT)
    node_off = model.site(names.PAYLOAD_NODE_SITE).pos
    data.qpos[pj.qposadr[0] : pj.qposadr[0] + 3] = init.payload_node - node_off - [0, 0, 0.05]
    data.qpos[pj.qposadr[0] + 3 : pj.qposadr[0] + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    mujoco.mj_step(model, data, nstep=int(40 / model.opt.timestep))
    assert np.abs(data.qvel).max() < 1e-3  # hanging still
    hooks = names.HOOKS[variant]
    up = 0.0
    for i in range(4):
        tension = data.sensordata[model.sensor(names.cable_sensor(i)).adr[0]]
        assert tension > 0
        tow = data.site_xpos[model.site(names.vehicle_site(i, "tow")).id]
        hook = data.site_xpos[model.site(names.hook_site(hooks[i])).id]
        u = (tow - hook) / np.linalg.norm(tow - hook)
        up += tension * u[2]
    assert up == pytest.approx(sc.payload.net_weight_n, rel=0.01)


def test_slack_cable_reads_zero_tension():
    sc = parse_scenario({"vehicle": {"initial_offset_m": 0.0}}, "test.toml")
    init = initial_state(sc, np.random.default_rng(0))
    hand = init.hand.copy()
    hand[0, 2] -= 0.8  # vehicle 1 sits lower, its cable hangs slack
    init = dataclasses.replace(init, hand=hand)
    spec = _held_vehicles_spec(sc, init)
    model = spec.compile()
    data = mujoco.MjData(model)
    pj = model.joint(names.PAYLOAD_JOINT)
    data.qpos[pj.qposadr[0] : pj.qposadr[0] + 3] = init.payload_node - model.site(names.PAYLOAD_NODE_SITE).pos
    data.qpos[pj.qposadr[0] + 3 : pj.qposadr[0] + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    mujoco.mj_step(model, data, nstep=int(20 / model.opt.timestep))
    tension = np.array([data.sensordata[model.sensor(names.cable_sensor(i)).adr[0]] for i in range(4)])
    length = np.array([data.ten_length[model.tendon(names.cable_tendon(i)).id] for i in range(4)])
    assert length[0] < sc.cable.length_m - 0.05
    assert tension[0] == 0.0
    assert (tension[1:] > 1.0).sum() >= 2  # the others hold the payload


def test_vehicle_drifts_with_the_current():
    current = np.array([0.3, -0.1, 0.0])
    sc, scene, data = _scene({"vehicle": {"net_buoyancy_n": 0.0}, "water": {"current_m_s": current.tolist()}})
    _slacken(scene)
    data.qvel[:] = 0
    mujoco.mj_step(scene.model, data, nstep=int(60 / scene.model.opt.timestep))
    for i in range(4):
        v = data.qvel[scene.vehicle_dof[i] : scene.vehicle_dof[i] + 3]
        # within 3 % of the current: the slender hull's lift still nudges it sideways as it turns
        assert np.linalg.norm(v - current) < 0.03 * np.linalg.norm(current)


@pytest.mark.parametrize("name", SHIPPED)
def test_every_scenario_compiles_and_steps_without_warnings(name):
    sc = load_scenario(name)
    init = initial_state(sc, np.random.default_rng(sc.seed))
    scene = build_scene(sc, init)
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    for _ in range(int(10 / (model.opt.timestep * 10))):
        data.ctrl[:] = rng.uniform(lo, hi) * 0.2  # deterministic noise, as Menagerie's tests do
        mujoco.mj_step(model, data, nstep=10)
    assert all(w.number == 0 for w in data.warning), [(i, w.number) for i, w in enumerate(data.warning)]
    assert np.isfinite(data.qpos).all()


def test_buoyancy_budget_of_the_shipped_scenarios_balances():
    for name in SHIPPED:
        sc = load_scenario(name)
        assert 4 * sc.vehicle.net_buoyancy_n == pytest.approx(sc.payload.net_weight_n), name


def test_a_body_without_buoyancy_falls_at_g():
    """With every gravcomp zeroed and the water's drag off, each free body falls from rest at 9.81 m/s²
    (the g that the buoyancy budget's gravcomp is computed with) and does not drift sideways."""
    _, scene, data = _scene()
    m = scene.model
    _slacken(scene)
    m.body_gravcomp[:] = 0.0
    m.opt.density, m.opt.viscosity = 0.0, 0.0
    m.opt.wind[:] = 0.0
    data.qvel[:] = 0
    mujoco.mj_forward(m, data)
    dofs = [scene.vehicle_dof[i] for i in range(4)] + [scene.payload_dof]
    z0 = data.qpos[[m.jnt_qposadr[m.dof_jntid[d]] + 2 for d in dofs]].copy()
    n = 50
    mujoco.mj_step(m, data, nstep=n)
    t = n * m.opt.timestep
    for d in dofs:
        np.testing.assert_allclose(data.qvel[d : d + 3], [0.0, 0.0, -9.81 * t], rtol=1e-9, atol=1e-12)
    fall = z0 - data.qpos[[m.jnt_qposadr[m.dof_jntid[d]] + 2 for d in dofs]]
    np.testing.assert_allclose(fall, 0.5 * 9.81 * t**2, rtol=0.05)  # ½ g t², to the integrator's step
