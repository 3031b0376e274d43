"""The scene builder: four UUVs, the payload, four tendon cables, obstacles and water, from a scenario.

Only this module and the sim loop touch MuJoCo. Buoyancy (gravcomp, ballasted to the shapes'
displacement), current, the cables and MuJoCo's ellipsoid lift and Munk terms live in the compiled
model; the hulls' quadratic drag and added mass, which MJCF cannot express, are applied by the
staged physics step (`uuvtransport.sim.physics`) and carried in the export as custom data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from uuvtransport.config.schema import CableConfig, ObstacleConfig, Scenario, trimmed_masses
from uuvtransport.fleet import GRAVITY_M_S2, HULL_VOLUME_M3, PAYLOAD_VOLUME_M3
from uuvtransport.kernels.surface import superquadric_mesh  # the one Γ = 1 mesh: scene, plots, replay
from uuvtransport.model import names
from uuvtransport.paths import resource_path

__all__ = [
    "GRAVITY",
    "CHILD_MASS",
    "InitialState",
    "add_cable",
    "add_segmented_cable",
    "cable_segment",
    "cable_laws",
    "place_cable",
    "cable_bias",
    "Scene",
    "build_spec",
    "trim_body",
    "build_scene",
    "superquadric_mesh",
    "yaw_pitch_quat",
]

GRAVITY = GRAVITY_M_S2
CHILD_MASS = 0.001  # kg; the jointless buoyancy body of models/*.xml
_MAX_TENSION_N = 1e12  # the cable actuators' upper force limit: only the lower one (0, no pushing) acts
# kg·m², each principal inertia of a cable node (a point mass on slide joints, which never turns): MuJoCo
# wants one above mjMINVAL, and its inertia box sets the only fluid force MuJoCo gives the node
NODE_INERTIA = 1e-14
# the connect constraints that pin a cable's end nodes to their vehicle and hook: the shortest time
# constant MuJoCo takes at the shipped step (2 dt) and an impedance near 1, so that a pin gives under
# a tension by far less than the segment it holds stretches (docs/model.md, "Cables with mass")
PIN_SOLREF = (0.0143, 1.0)
PIN_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class InitialState:
    """Where everything starts.

    Attributes:
        hand: (4, 3) hand-point positions, m.
        heading: (4,) headings φ, rad.
        speed: (4,) surge speeds, m/s.
        payload_node: (3,) payload node position, m.
        payload_quat: (4,) the payload's orientation (w, x, y, z); level by default.
    """

    hand: np.ndarray
    heading: np.ndarray
    speed: np.ndarray
    payload_node: np.ndarray
    payload_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))


@dataclass
class Scene:
    """A compiled scene with the ids the loop reads, looked up once by name."""

    model: mujoco.MjModel
    spec: mujoco.MjSpec
    vehicle_bodies: np.ndarray  # (4,) body ids
    vehicle_qpos: np.ndarray  # (4,) qpos addresses of the free joints
    vehicle_dof: np.ndarray  # (4,) dof addresses
    hand_sites: np.ndarray  # (4,)
    tow_sites: np.ndarray  # (4,)
    actuators: np.ndarray  # (4, 3) actuator ids (surge, pitch, yaw)
    payload_body: int
    payload_qpos: int
    payload_dof: int
    node_site: int
    hook_sites: np.ndarray  # (4,) the hook each cable holds
    cables: np.ndarray  # (4,) tendon ids
    cable_sensors: np.ndarray  # (4,) sensordata addresses of their tensions
    cable_actuators: np.ndarray  # (4,) the actuators whose bias is the cable law (at the hook)
    cable_segments: np.ndarray  # (4, s) every segment's actuator, tow end first (s = 1: massless cables)
    obstacle_bodies: np.ndarray  # (k,) body ids (mocap bodies for moving obstacles, else -1)
    obstacle_mocap: np.ndarray  # (k,) mocap ids, -1 for static obstacles
    obstacle_geoms: np.ndarray  # (k,)
    collision_geoms: np.ndarray  # (5,) vehicle hulls then the payload hull


def yaw_pitch_quat(heading: float, pitch: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a body yawed by `heading` then pitched nose-up by `pitch`, rad."""
    qz = np.array([np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)])
    qy = np.array([np.cos(-pitch / 2), 0.0, np.sin(-pitch / 2), 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qy)
    return out


def _add_obstacle(spec: mujoco.MjSpec, o: ObstacleConfig) -> None:
    moving = o.motion != "static"
    body = spec.worldbody.add_body(name=names.obstacle_body(o.name), pos=list(o.center_m), mocap=moving)
    common = dict(name=names.obstacle_geom(o.name), contype=1, conaffinity=2, rgba=[0.45, 0.5, 0.55, 1.0])
    if moving:
        common["rgba"] = [0.55, 0.35, 0.6, 1.0]
    if o.shape == "sphere":
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[o.size_m[0], 0, 0], **common)
        return
    verts, faces = superquadric_mesh(np.asarray(o.size_m), np.asarray(o.exponents))
    mesh_name = f"obstacle/{o.name}/mesh"
    spec.add_mesh(name=mesh_name, uservert=verts.ravel().tolist(), userface=faces.ravel().tolist())
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, **common)


def cable_bias(axial_stiffness_n: float, axial_damping_ns: float, rest_length_m: ArrayLike) -> np.ndarray:
    """(..., 3) `actuator_biasprm[:3]` of cable actuators of rest length(s) L, m: the tension law
    T = EA·ε + C·ε̇, ε = (ℓ − L)/L (docs/model.md, "Cables").

    The actuator acts on its tendon with gear −1, so its length is −ℓ and its force T (clamped to
    [0, ∞) by its forcerange: a cable cannot push) pulls the tendon's ends together:
    T = b0 + b1·(−ℓ) + b2·(−ℓ̇) with b0 = −EA, b1 = −EA/L, b2 = −C/L. A broken cable: EA = C = 0.
    """
    L = np.maximum(np.asarray(rest_length_m, dtype=float), 1e-9)
    return np.stack([np.full_like(L, -axial_stiffness_n), -axial_stiffness_n / L, -axial_damping_ns / L], -1)


def add_cable(
    spec: mujoco.MjSpec,
    name: str,
    sensor: str | None,
    sites: tuple[str, ...],
    cable: CableConfig,
    rest_length_m: float | None = None,
) -> None:
    """A tension-only Kelvin–Voigt cable through `sites`: a spatial tendon, the actuator whose affine
    bias is the cable law (`cable_bias`), and (unless `sensor` is None) an `actuatorfrc` sensor that
    reads its tension in N.

    The law is MuJoCo's own actuator bias, so the exported scene carries it, the implicitfast integrator
    takes its damping implicitly, and no Python runs inside the physics step. Where the cable is slack
    by less than C/EA·ℓ̇ (a fraction of a millimetre at the defaults) the clamp lets the dashpot start
    pulling a moment early; the tension rises from zero continuously instead of jumping to C·ε̇.
    """
    L = cable.length_m if rest_length_m is None else rest_length_m
    ten = spec.add_tendon(name=name, width=0.01, rgba=[0.1, 0.1, 0.1, 1.0])
    for s in sites:
        ten.wrap_site(s)
    spec.add_actuator(
        name=name,
        target=name,
        trntype=mujoco.mjtTrn.mjTRN_TENDON,
        gear=[-1.0, 0, 0, 0, 0, 0],
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        gainprm=[0.0] * 10,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
        biasprm=[*cable_bias(cable.axial_stiffness_n, cable.axial_damping_ns, L), 0, 0, 0, 0, 0, 0, 0],
        ctrllimited=mujoco.mjtLimited.mjLIMITED_FALSE,
        forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
        forcerange=[0.0, _MAX_TENSION_N],
    )
    if sensor is not None:
        spec.add_sensor(
            name=sensor,
            type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname=name,
        )


def cable_segment(cable: str, k: int, n: int) -> str:
    """The tendon (and actuator) of segment k (1-based from the tow end) of an n-segment cable: the
    hook segment (k = n) carries the cable's own name, so that `Scene.cables`, its sensor and the
    Simulation's tension handling read the tension at the hook as for a massless cable."""
    return cable if k == n else names.cable_segment(cable, k)


def add_segmented_cable(
    spec: mujoco.MjSpec,
    name: str,
    sensor: str,
    root_site: str,
    hook_site: str,
    cable: CableConfig,
    water_density: float,
) -> None:
    """A cable with mass, lumped as MoorDyn lumps a mooring line: n = cable.segments ≥ 2 elastic
    segments of rest length ℓ = L/n between n + 1 point-mass nodes, node 0 pinned to `root_site` and
    node n to `hook_site` (docs/model.md, "Cables with mass").

    - Node k is a body on three world-aligned slide joints, the child of node k − 1 (node 0 the child
      of the world, at its origin): node 0's joint position is its position and node k's its offset
      from node k − 1, so each segment owns the three dofs of the node at its far end and the whole
      line is one kinematic tree. `sim.cable_line` can then put every segment's stiffness and damping,
      and every node's drag and added mass, into the mass matrix exactly (the staged step): MuJoCo's
      implicitfast keeps no entry of M, and so no implicit coupling, between two trees.
    - Mass μ·ℓ (μ·ℓ/2 at the two end nodes: MoorDyn's nodes), buoyancy ρ·(π d²/4)·(its length of
      line)·g through gravcomp, no geom: nothing collides with it, and MuJoCo's fluid model gives it
      only the inertia-box drag of its NODE_INERTIA (below 1e-7 N at 1 m/s).
    - The end nodes are held on their sites by `connect` equality constraints (PIN_SOLREF,
      PIN_SOLIMP: stiff beside a segment), so the vehicle's and the payload's trees stay their own.
    - Each segment is a two-site spatial tendon with an actuator (`add_cable`'s) whose `biasprm[3:6]`
      hold its law on rest length ℓ, T = max(0, EA·(ℓ_k − ℓ)/ℓ + C·ℓ̇_k/ℓ) (the clamped law of the
      massless cable; MoorDyn's damps a slack segment too), and whose `biasprm[:3]` are zero: MuJoCo
      applies nothing, `sim.cable_line` applies the law implicitly, and cable events and breaks
      write the law where they write a massless cable's (`cable_laws`). The hook segment is named
      `name`; its `actuatorfrc` sensor `sensor` reads the tension `sim.cable_line` writes after
      each step.
    - Plain `mj_step` of such a model runs a line of free nodes: the line lives in the staged step.
    """
    n = cable.segments
    seg = cable.length_m / n
    gc = water_density * np.pi * cable.diameter_m**2 / 4.0 / cable.mass_per_m_kg  # displaced water / mass
    body = spec.worldbody
    for k in range(n + 1):
        share = 0.5 if k in (0, n) else 1.0
        body = body.add_body(
            name=names.cable_node(name, k),
            pos=[0.0, 0.0, 0.0],
            gravcomp=gc,
            mass=cable.mass_per_m_kg * seg * share,
            inertia=[NODE_INERTIA] * 3,
            explicitinertial=True,
        )
        for axis, joint in zip(np.eye(3), names.cable_node_joints(name, k), strict=True):
            body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist())
        body.add_site(name=names.cable_node(name, k), pos=[0, 0, 0])
    for k, site in ((0, root_site), (n, hook_site)):
        spec.add_equality(
            name=names.cable_node(name, k) + "/pin",
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=names.cable_node(name, k),
            name2=site,
            solref=list(PIN_SOLREF),
            solimp=list(PIN_SOLIMP),
        )
    for k in range(1, n + 1):
        seg_name = cable_segment(name, k, n)
        sites = (names.cable_node(name, k - 1), names.cable_node(name, k))
        add_cable(spec, seg_name, sensor if k == n else None, sites, cable, seg)
        act = spec.actuator(seg_name)
        prm = list(act.biasprm)
        act.biasprm = [0.0, 0.0, 0.0, *prm[:3], 0.0, 0.0, 0.0, 0.0]  # the law for sim.cable_line (above)


def cable_laws(cable: CableConfig, rest_length_m: ArrayLike, broken: ArrayLike) -> np.ndarray:
    """(c, s, 3) `actuator_biasprm[:3]` of c massless cables (s = 1), or (c, s, 6) `actuator_biasprm[:6]`
    of cables with s segments (`Scene.cable_segments`), rest lengths (c,) m, broken (c,) bool: each
    segment gets the law on
    1/s of its cable's rest length (paying out or taking up changes every segment alike), and a broken
    cable loses the law of its hook segment (a cable with mass then hangs from its vehicle)."""
    s = max(cable.segments, 1)
    rest = np.asarray(rest_length_m, dtype=float)
    rest = np.broadcast_to(rest[:, None] / s, (rest.shape[0], s))
    bias = cable_bias(cable.axial_stiffness_n, cable.axial_damping_ns, rest)
    if cable.segments:  # the law in biasprm[3:6], for sim.cable_line (`add_segmented_cable`)
        bias = np.concatenate([np.zeros_like(bias), bias], -1)
    bias[np.asarray(broken, dtype=bool), -1] = 0.0
    return bias


def _path_nodes(root: np.ndarray, end: np.ndarray, length: float, n: int) -> np.ndarray:
    """(n − 1, 3) node positions of an n-segment line of `length` m from `root` to `end`: evenly spaced
    on the chord if it is at least `length` long, else at arc lengths k·length/n along a V of total
    length `length` sagging down from the chord in its vertical plane."""
    d = float(np.linalg.norm(end - root))
    frac = np.arange(1, n) / n
    if d >= length:
        return root + frac[:, None] * (end - root)
    u = (end - root) / d if d > 1e-9 else np.array([0.0, 0.0, -1.0])
    down = np.array([0.0, 0.0, -1.0]) + u[2] * u  # −z less its component along u
    if np.linalg.norm(down) < 1e-6:  # a vertical line: sag sideways
        down = np.array([1.0, 0.0, 0.0]) - u[0] * u
    down /= np.linalg.norm(down)
    mid = (root + end) / 2.0 + np.sqrt(max((length / 2) ** 2 - (d / 2) ** 2, 0.0)) * down
    s = frac * 2.0  # arc length over half the length: 0 at the root, 1 at the V's corner, 2 at the end
    first = root + np.minimum(s, 1.0)[:, None] * (mid - root)
    second = mid + np.maximum(s - 1.0, 0.0)[:, None] * (end - mid)
    return np.where((s <= 1.0)[:, None], first, second)


def place_cable(model: mujoco.MjModel, data: mujoco.MjData, name: str, n: int, length: float) -> None:
    """Lay the n + 1 nodes of cable `name` (n segments, `length` m) from its root site to its hook
    (`_path_nodes`), each moving with the velocity interpolated between its two ends'. Needs the
    kinematics of the bodies the cable ends on (`mj_kinematics`); runs `mj_forward` to read the ends'
    velocities, and leaves the nodes' kinematics stale."""
    pins = [model.equality(names.cable_node(name, k) + "/pin") for k in (0, n)]
    root_site, hook_site = (int(p.obj2id[0]) for p in pins)
    root, end = data.site_xpos[root_site].copy(), data.site_xpos[hook_site].copy()
    nodes = np.vstack([root, _path_nodes(root, end, length, n), end])
    joints = [model.joint(names.cable_node_joints(name, k)[0]) for k in range(n + 1)]
    prev = np.zeros(3)  # node 0 hangs from the world's origin
    for k, jnt in enumerate(joints):
        adr = int(jnt.qposadr[0])
        data.qpos[adr : adr + 3] = nodes[k] - prev
        prev = nodes[k]
    mujoco.mj_forward(model, data)
    vel = np.zeros((2, 6))
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, root_site, vel[0], 0)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, hook_site, vel[1], 0)
    v = vel[0, 3:] + (np.arange(n + 1) / n)[:, None] * (vel[1, 3:] - vel[0, 3:])
    prev = np.zeros(3)
    for k, jnt in enumerate(joints):
        dof = int(jnt.dofadr[0])
        data.qvel[dof : dof + 3] = v[k] - prev
        prev = v[k]


def trim_body(
    spec: mujoco.MjSpec, body: str, mass_kg: float, volume_m3: float, density: float
) -> mujoco.MjsBody:
    """Ballast a model file's `body` and set its buoyancy (docs/model.md, "Buoyancy").

    The body and its jointless child "buoyancy" weigh `mass_kg` in all: the ballast that trims the dry
    structure sits at the centre of mass, so the file's inertia stands. The child lifts ρ·g·V, the
    displacement of the shape that carries the body's drag and added mass, at its offset above the
    centre of mass (the righting moment); the body's own gravcomp is 0.

    Returns:
        the trimmed body, for attaching.
    """
    hull = spec.body(body)
    hull.mass = mass_kg - CHILD_MASS
    hull.gravcomp = 0.0
    spec.body("buoyancy").gravcomp = density * volume_m3 / CHILD_MASS
    return hull


def build_spec(sc: Scenario, initial: InitialState | None = None) -> mujoco.MjSpec:
    """Assemble the scene's MjSpec from a scenario.

    Args:
        sc: the validated scenario.
        initial: where to start; if given, it is stored as the keyframe "start".
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"uuvtransport_{sc.name}"
    spec.compiler.autolimits = True
    opt = spec.option
    opt.timestep = sc.sim.timestep_s
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.density = sc.water.density_kg_m3
    opt.viscosity = sc.water.viscosity_pa_s
    opt.wind = list(sc.water.current_m_s)
    opt.gravity = [0.0, 0.0, -GRAVITY]
    spec.visual.headlight.ambient = [0.4, 0.4, 0.45]
    spec.stat.extent = 10.0
    spec.worldbody.add_light(
        name="sun", pos=[0, 0, 100], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )
    # water-coloured surroundings for the renderer (visual only)
    spec.add_texture(
        name="water",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.25, 0.45, 0.6],
        rgb2=[0.02, 0.08, 0.15],
        width=256,
        height=1536,
    )

    L = sc.vehicle.hand_offset_m
    limits = sc.vehicle.limits
    m_vehicle, m_payload = trimmed_masses(sc)
    for i in range(names.N_VEHICLES):
        # attaching moves the child out of its spec: parse a fresh copy for each vehicle
        child = mujoco.MjSpec.from_file(str(resource_path("models", names.VEHICLE_FILE)))
        hull = trim_body(child, "uuv", m_vehicle, HULL_VOLUME_M3, sc.water.density_kg_m3)
        child.site("hand").pos = [L, 0, 0]
        child.site("tow").pos = [L, 0, 0]
        for axis, lim in zip(names.ACTUATORS, limits, strict=True):
            child.actuator(axis).ctrlrange = [-lim, lim]
        frame = spec.worldbody.add_frame()
        body = frame.attach_body(hull, names.vehicle_prefix(i), "")
        body.add_freejoint(name=names.vehicle_joint(i))

    child = mujoco.MjSpec.from_file(str(resource_path("models", names.PAYLOAD_FILES[sc.payload.variant])))
    hull = trim_body(child, "payload", m_payload, PAYLOAD_VOLUME_M3, sc.water.density_kg_m3)
    frame = spec.worldbody.add_frame()
    body = frame.attach_body(hull, names.PAYLOAD_PREFIX, "")
    body.add_freejoint(name=names.PAYLOAD_JOINT)

    hooks = names.HOOKS[sc.payload.variant]
    for i in range(names.N_VEHICLES):
        tow, hook = names.vehicle_site(i, "tow"), names.hook_site(hooks[i])
        if sc.cable.segments:
            add_segmented_cable(
                spec,
                names.cable_tendon(i),
                names.cable_sensor(i),
                tow,
                hook,
                sc.cable,
                sc.water.density_kg_m3,
            )
        else:
            add_cable(spec, names.cable_tendon(i), names.cable_sensor(i), (tow, hook), sc.cable)

    for o in sc.obstacles:
        _add_obstacle(spec, o)

    spec.worldbody.add_camera(name="overview", pos=[-20, -20, 30], xyaxes=[1, -1, 0, 0.4, 0.4, 0.8])
    if initial is not None:
        qpos, qvel, mpos = _initial_arrays(spec, sc, initial)
        spec.add_key(name="start", qpos=qpos.tolist(), qvel=qvel.tolist(), mpos=mpos.tolist())
    return spec


def _initial_arrays(
    spec: mujoco.MjSpec, sc: Scenario, init: InitialState
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = spec.compile()
    data = mujoco.MjData(model)
    set_initial_state(model, data, sc, init)
    mpos = data.mocap_pos.ravel().copy()
    return data.qpos.copy(), data.qvel.copy(), mpos


def set_initial_state(model: mujoco.MjModel, data: mujoco.MjData, sc: Scenario, init: InitialState) -> None:
    """Place the vehicles (level, heading `init.heading`), the payload and moving obstacles at t = 0."""
    L = sc.vehicle.hand_offset_m
    mujoco.mj_resetData(model, data)
    for i in range(names.N_VEHICLES):
        jnt = model.joint(names.vehicle_joint(i))
        e1 = np.array([np.cos(init.heading[i]), np.sin(init.heading[i]), 0.0])
        adr, dof = jnt.qposadr[0], jnt.dofadr[0]
        data.qpos[adr : adr + 3] = init.hand[i] - L * e1
        data.qpos[adr + 3 : adr + 7] = yaw_pitch_quat(init.heading[i], 0.0)
        data.qvel[dof : dof + 3] = init.speed[i] * e1
    jnt = model.joint(names.PAYLOAD_JOINT)
    node_offset = model.site(names.PAYLOAD_NODE_SITE).pos
    adr = jnt.qposadr[0]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(init.payload_quat, dtype=float))
    data.qpos[adr : adr + 3] = init.payload_node - rot.reshape(3, 3) @ node_offset
    data.qpos[adr + 3 : adr + 7] = init.payload_quat
    for o in sc.obstacles:
        b = model.body(names.obstacle_body(o.name))
        if b.mocapid[0] >= 0:
            data.mocap_pos[b.mocapid[0]] = o.center_m
    if sc.cable.segments:
        mujoco.mj_kinematics(model, data)
        for i in range(names.N_VEHICLES):
            place_cable(model, data, names.cable_tendon(i), sc.cable.segments, sc.cable.length_m)
    mujoco.mj_forward(model, data)


def build_scene(sc: Scenario, initial: InitialState | None = None) -> Scene:
    """Compile the scenario's scene and look up, by name, every id the loop needs."""
    spec = build_spec(sc, initial)
    model = spec.compile()
    n = names.N_VEHICLES
    s = max(sc.cable.segments, 1)
    hooks = names.HOOKS[sc.payload.variant]
    vj = [model.joint(names.vehicle_joint(i)) for i in range(n)]
    pj = model.joint(names.PAYLOAD_JOINT)
    obs_b = [model.body(names.obstacle_body(o.name)) for o in sc.obstacles]
    return Scene(
        model=model,
        spec=spec,
        vehicle_bodies=np.array([model.body(names.vehicle_body(i)).id for i in range(n)]),
        vehicle_qpos=np.array([j.qposadr[0] for j in vj]),
        vehicle_dof=np.array([j.dofadr[0] for j in vj]),
        hand_sites=np.array([model.site(names.vehicle_site(i, "hand")).id for i in range(n)]),
        tow_sites=np.array([model.site(names.vehicle_site(i, "tow")).id for i in range(n)]),
        actuators=np.array(
            [[model.actuator(names.vehicle_actuator(i, a)).id for a in names.ACTUATORS] for i in range(n)]
        ),
        payload_body=model.body(names.PAYLOAD_BODY).id,
        payload_qpos=int(pj.qposadr[0]),
        payload_dof=int(pj.dofadr[0]),
        node_site=model.site(names.PAYLOAD_NODE_SITE).id,
        hook_sites=np.array([model.site(names.hook_site(h)).id for h in hooks]),
        cables=np.array([model.tendon(names.cable_tendon(i)).id for i in range(n)]),
        cable_sensors=np.array([model.sensor(names.cable_sensor(i)).adr[0] for i in range(n)]),
        cable_actuators=np.array([model.actuator(names.cable_tendon(i)).id for i in range(n)]),
        cable_segments=np.array(
            [
                [model.actuator(cable_segment(names.cable_tendon(i), k, s)).id for k in range(1, s + 1)]
                for i in range(n)
            ]
        ).reshape(n, s),
        obstacle_bodies=np.array([b.id for b in obs_b], dtype=int),
        obstacle_mocap=np.array([b.mocapid[0] for b in obs_b], dtype=int),
        obstacle_geoms=np.array(
            [model.geom(names.obstacle_geom(o.name)).id for o in sc.obstacles], dtype=int
        ),
        collision_geoms=np.array(
            [model.geom(names.vehicle_geom(i)).id for i in range(n)] + [model.geom(names.PAYLOAD_GEOM).id]
        ),
    )
