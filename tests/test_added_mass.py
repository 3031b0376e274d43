"""Added mass: Lamb's ellipsoid formula, its place in MuJoCo's mass matrix, and the opt-in switch."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from uuvtransport import Simulation, load_scenario
from uuvtransport.config.schema import ScenarioError
from uuvtransport.model.scene import build_scene
from uuvtransport.reference.hydro import added_mass, shape_integrals
from uuvtransport.sim.build import initial_state
from uuvtransport.sim.physics import HydroStep, for_scene, m_index

HULL = (0.4, 0.08, 0.08)
PAYLOAD = (0.3, 0.2, 0.15)


def test_sphere_gives_half_the_displaced_mass_and_no_rotation():
    r, rho = 0.25, 1025.0
    am = added_mass((r, r, r), rho)
    np.testing.assert_allclose(am[:3], rho * 4 / 3 * math.pi * r**3 / 2, rtol=1e-10)
    np.testing.assert_array_equal(am[3:], 0.0)
    np.testing.assert_allclose(shape_integrals((r, r, r)), 2 / 3, rtol=1e-10)


def test_the_notes_figures():
    np.testing.assert_allclose(
        added_mass(HULL, 1000.0), [0.634, 9.589, 9.589, 0.0, 0.2498, 0.2498], atol=1e-3
    )
    np.testing.assert_allclose(added_mass(PAYLOAD, 1000.0)[:3], [9.45, 19.02, 32.66], atol=0.01)


def test_prolate_closed_form_and_the_integrals_sum_to_two():
    a, b = 0.4, 0.08
    e = math.sqrt(1 - (b / a) ** 2)
    alpha0 = 2 * (1 - e * e) / e**3 * (0.5 * math.log((1 + e) / (1 - e)) - e)
    assert shape_integrals((a, b, b))[0] == pytest.approx(alpha0, rel=1e-10)
    assert shape_integrals(PAYLOAD).sum() == pytest.approx(2.0, rel=1e-12)


def test_permuting_the_axes_permutes_the_terms():
    base = added_mass(PAYLOAD, 1000.0)
    for perm in itertools.permutations(range(3)):
        got = added_mass(np.asarray(PAYLOAD)[list(perm)], 1000.0)
        np.testing.assert_allclose(got[:3], base[:3][list(perm)], rtol=1e-10)
        np.testing.assert_allclose(got[3:], base[3:][list(perm)], rtol=1e-9)


@pytest.mark.parametrize("size", [HULL, PAYLOAD, (0.5, 0.3, 0.1)])
def test_matches_mujocos_own_virtual_mass(size):
    """MuJoCo computes the same potential-flow terms for its Munk forces (geom_fluid[6:12] per ρ)."""
    xml = (
        '<mujoco><worldbody><body><freejoint/><geom type="ellipsoid" size="{} {} {}" '
        'fluidshape="ellipsoid"/></body></worldbody></mujoco>'
    ).format(*size)
    model = mujoco.MjModel.from_xml_string(xml)
    np.testing.assert_allclose(
        added_mass(size, 1000.0), 1000.0 * model.geom_fluid[0, 6:12], rtol=1e-6, atol=1e-9
    )


def _body(ratio: float) -> tuple[mujoco.MjModel, np.ndarray]:
    """A 10 kg hull on a free joint in water, weight cancelled, with a child body (else MuJoCo keeps a
    diagonal free-joint block); added mass `ratio` × the body's mass and inertia per axis."""
    xml = """<mujoco><option density="1000" viscosity="0.0009" integrator="implicitfast" timestep="0.00714"/>
    <worldbody><body name="b" gravcomp="1"><freejoint/>
    <inertial pos="0 0 0" mass="10" diaginertia="0.032 0.33 0.33"/>
    <geom name="g" type="ellipsoid" size="0.4 0.08 0.08" fluidshape="ellipsoid" density="0"/>
    <body name="c" gravcomp="1"><inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/></body>
    </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    return model, ratio * np.array([10.001, 10.001, 10.001, 0.032, 0.33, 0.33])


@pytest.mark.parametrize("ratio", [0.5, 3.0])
def test_exact_response_from_the_first_step_and_stable(ratio):
    model, terms = _body(ratio)
    data = mujoco.MjData(model)
    quat = np.array([0.9, 0.2, 0.3, 0.25])
    data.qpos[3:7] = quat / np.linalg.norm(quat)  # tilted: the world-frame block is not diagonal
    mujoco.mj_forward(model, data)
    am = HydroStep(model, [model.body("b").id], np.zeros((1, 6)), terms[None, :], geoms=[model.geom("g").id])
    rot = data.xmat[1].reshape(3, 3)
    f_body = np.array([4.0, 2.0, -1.0])
    data.xfrc_applied[1, :3] = rot @ f_body
    expected = f_body / (10.001 + terms[:3])
    for _ in range(3):
        am.step(model, data)
        a_body = data.xmat[1].reshape(3, 3).T @ data.qacc[:3]
        np.testing.assert_allclose(a_body, expected, rtol=0.01)
    for _ in range(3000):  # 21 s under a constant force: settles at the drag-limited speed
        am.step(model, data)
    assert np.all(np.isfinite(data.qvel)) and np.abs(data.qvel).max() < 5.0
    # without the option the same body accelerates at F/m: the check can fail
    mujoco.mj_resetData(model, data)
    data.xfrc_applied[1, :3] = f_body
    mujoco.mj_step(model, data)
    assert data.qacc[0] == pytest.approx(4.0 / 10.001, rel=1e-3)


def test_a_simple_body_is_refused():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size=".1"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="simple body"):
        HydroStep(model, [1], np.zeros((1, 6)), np.ones((1, 6)))


@pytest.mark.parametrize("name", ["single_lift", "double_lift"])
def test_m_addresses_agree_with_mj_fullM(name):
    sc = load_scenario(name)
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(0)))
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("start").id)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    am = for_scene(scene, sc)
    for dof in am.dof:
        for i, j in itertools.product(range(6), range(6)):
            if j <= i:
                assert data.M[m_index(model, dof + i, dof + j)] == full[dof + i, dof + j]
    # the added terms land where mj_fullM reads them
    am.add(model, data)
    after = np.zeros_like(full)
    mujoco.mj_fullM(model, data, after)
    diff = after - full
    for k, dof in enumerate(am.dof):
        rot = data.xmat[am.bodies[k]].reshape(3, 3)
        np.testing.assert_allclose(
            diff[dof : dof + 3, dof : dof + 3], rot @ np.diag(am.terms[k, :3]) @ rot.T, atol=1e-12
        )
        np.testing.assert_allclose(np.diag(diff)[dof + 3 : dof + 6], am.terms[k, 3:], atol=1e-12)
    mask = np.zeros_like(diff, dtype=bool)
    for dof in am.dof:
        mask[dof : dof + 3, dof : dof + 3] = True
        mask[np.arange(dof + 3, dof + 6), np.arange(dof + 3, dof + 6)] = True
    assert np.all(diff[~mask] == 0.0)


def test_on_is_the_default_path_and_off_changes_the_run():
    short = {"duration_s": 3.0}
    default = Simulation(load_scenario("single_lift", overrides=short))
    off = Simulation(load_scenario("single_lift", overrides={**short, "water.added_mass": False}))
    on = Simulation(load_scenario("single_lift", overrides={**short, "water.added_mass": True}))
    results = []
    for sim in (default, off, on):
        sim.reset()
        results.append(sim.run(handle_signals=False))
    assert default.world.hydro.with_mass and not off.world.hydro.with_mass and on.world.hydro.with_mass
    d0, d1, d2 = (r.summary.to_dict() for r in results)
    for d in (d0, d1, d2):
        for k in ("wall_time_s", "realtime_factor"):
            d.pop(k, None)
    assert d0 == d2
    np.testing.assert_array_equal(results[0].trace.edge_error, results[2].trace.edge_error)
    assert d0["status"] == "timeout"  # on: stable in the coupled system with taut cables
    assert not np.array_equal(results[0].trace.edge_error, results[1].trace.edge_error)


def test_overrides_need_six_values_and_replace_the_geometry():
    with pytest.raises(ScenarioError, match="6 numbers"):
        load_scenario("single_lift", overrides={"payload.added_mass": [1.0, 2.0]})
    sc = load_scenario(
        "single_lift", overrides={"water.added_mass": True, "payload.added_mass": [1, 2, 3, 4, 5, 6]}
    )
    scene = build_scene(sc, initial_state(sc, np.random.default_rng(0)))
    am = for_scene(scene, sc)
    np.testing.assert_array_equal(am.terms[-1], [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(am.terms[0], added_mass(HULL, 1000.0))


def test_the_exported_scene_carries_the_terms_and_says_mujoco_cannot_apply_them(tmp_path):
    from uuvtransport.cli import main

    out = tmp_path / "scene.xml"
    assert main(["export-model", "single_lift", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("<!-- uuvtransport: MuJoCo's dynamics can express neither the hulls' anisotropic")
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nnumeric == 14  # added mass and quadratic drag of five hulls, fin lift of four
    # MJCF writes six significant digits
    np.testing.assert_allclose(
        model.numeric("added_mass:uuv_1/uuv").data, added_mass(HULL, 1000.0), rtol=1e-5
    )
    assert model.numeric("added_mass:payload/payload").data[2] == pytest.approx(32.66, abs=0.01)


def test_an_exported_scene_with_cables_with_mass_says_plain_mujoco_runs_them_dry(tmp_path):
    """The lumped line's drag, added mass and implicit stiffness live outside MJCF (issue 22): the file
    must say so, and only when the scenario has such lines."""
    from uuvtransport.cli import main
    from uuvtransport.config.schema import load_scenario
    from uuvtransport.paths import scenario_path

    sc = tmp_path / "segmented.toml"
    text = scenario_path("single_lift").read_text()
    sc.write_text(text.replace("[cable]\n", "[cable]\nsegments = 4\n", 1))
    assert load_scenario(str(sc)).cable.segments == 4
    out, plain = tmp_path / "seg.xml", tmp_path / "plain.xml"
    assert main(["export-model", str(sc), "-o", str(out)]) == 0
    assert main(["export-model", "single_lift", "-o", str(plain)]) == 0
    assert "lumped-mass lines" in out.read_text().split("<mujoco")[0]
    assert "lumped-mass lines" not in plain.read_text()
    # it loads (MuJoCo's writer drops a geomless body's explicit inertial unless told to save them),
    # with the masses the scene was built with: the file is the scene, not a look-alike
    loaded = mujoco.MjModel.from_xml_path(str(out))
    scene = build_scene(
        load_scenario(str(sc)), initial_state(load_scenario(str(sc)), np.random.default_rng(0))
    )
    np.testing.assert_allclose(loaded.body_mass, scene.model.body_mass, rtol=1e-5)
