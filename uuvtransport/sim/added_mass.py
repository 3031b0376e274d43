"""Added mass in the mass matrix: one MuJoCo physics step with the −m_A·v̇ inertia MuJoCo leaves out.

MuJoCo's ellipsoid fluid model applies the velocity terms of the added-mass force (Munk, Coriolis) but
not the inertia −m_A·v̇ (docs/mujoco-notes.md, "Added mass"). Applying it as a force from the last
step's acceleration diverges at m_A/m ≥ 1.5; putting it into the generalised mass matrix is exact and
unconditionally stable. `AddedMass.step` runs the stages of `mj_step` by hand:

1. `mj_step1`: position stage (M = CRB + armature in `d.M`, its factor, the constraints) and velocity
   stage (the fluid forces in `qfrc_passive`).
2. For each body with a free joint: add R·diag(m_t)·Rᵀ to the 3×3 translational block of `d.M`
   (a free joint's linear dofs are world-aligned) and diag(m_r) to the rotational diagonal (its angular
   dofs are body-aligned), m_t, m_r the body-frame added mass (`reference.hydro.added_mass`); and
   add +R·(m_t ∘ (ω × v_r)) to `qfrc_passive`, because the world-frame block realises
   −m_t∘(v̇ + ω × v) in body axes where Kirchhoff's equations want −m_t∘v̇ (MuJoCo already applies the
   (m_A∘v) × ω part). v_r is the velocity relative to the current (`opt.wind`), as MuJoCo's.
3. `mj_factorM` (the factor L'DL the smooth acceleration and the constraint solver use) and
   `mj_projectConstraint` (efc_AR etc. for the dual solvers; nothing for Newton, where the solver
   reads `d.M` itself), then `mj_step2`, whose implicitfast integrator builds qH = M − h·qDeriv
   from the modified `d.M` (MuJoCo engine_forward.c, mj_implicitSkip).

MuJoCo 4 keeps M as a CSR lower triangle (`M_rowadr`, `M_rownnz`, `M_colind`, the diagonal last in
each row); the addresses are looked up once at construction (`test_added_mass.py` checks them
against `mj_fullM`). The ellipsoid's centre and axes must be the body frame's (checked).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from numba import njit

from uuvtransport.config.schema import Scenario
from uuvtransport.fleet import N_VEHICLES
from uuvtransport.kernels import bind
from uuvtransport.model.scene import Scene
from uuvtransport.reference.hydro import added_mass

__all__ = ["AddedMass", "m_index", "scene_terms", "for_scene", "export_terms", "EXPORT_NOTE"]

_LOWER = ((0, 0), (1, 0), (1, 1), (2, 0), (2, 1), (2, 2))  # the translational block's lower triangle
_ROWS = np.array([r for r, _ in _LOWER])
_COLS = np.array([c for _, c in _LOWER])


def m_index(model: mujoco.MjModel, i: int, j: int) -> int:
    """Address in `data.M` of the mass-matrix element (i, j), j ≤ i (MuJoCo's CSR lower triangle)."""
    if j > i:
        i, j = j, i
    adr, nnz = int(model.M_rowadr[i]), int(model.M_rownnz[i])
    cols = model.M_colind[adr : adr + nnz]
    k = int(np.searchsorted(cols, j))
    if k >= nnz or cols[k] != j:
        # MuJoCo keeps a "simple" body's free-joint block diagonal (a free body without children whose
        # inertial frame is its own): give it a child body, as the scene's hulls have
        raise ValueError(f"M({i}, {j}) is structurally zero (a simple body: give it a child body)")
    return adr + k


@njit(cache=True)
def _add_terms(
    xmat: np.ndarray,
    qvel: np.ndarray,
    wind: np.ndarray,
    mass: np.ndarray,
    qfrc_passive: np.ndarray,
    bodies: np.ndarray,
    dof: np.ndarray,
    lin_adr: np.ndarray,
    rot_adr: np.ndarray,
    terms: np.ndarray,
) -> None:
    """In place: M += R diag(m_t) Rᵀ (lower triangle, at lin_adr) and diag(m_r) (at rot_adr);
    qfrc_passive += R (m_t ∘ (ω × Rᵀ(v − wind))) for each body (the module's docstring)."""
    for k in range(bodies.shape[0]):
        r = xmat[bodies[k]].reshape(3, 3)
        mt = terms[k, :3]
        for n in range(6):
            i, j = _ROWS[n], _COLS[n]
            mass[lin_adr[k, n]] += (
                r[i, 0] * mt[0] * r[j, 0] + r[i, 1] * mt[1] * r[j, 1] + r[i, 2] * mt[2] * r[j, 2]
            )
        for n in range(3):
            mass[rot_adr[k, n]] += terms[k, 3 + n]
        d = dof[k]
        w = qvel[d + 3 : d + 6]
        vb = np.zeros(3)  # Rᵀ (v − wind)
        for i in range(3):
            for j in range(3):
                vb[i] += r[j, i] * (qvel[d + j] - wind[j])
        c = np.empty(3)
        c[0] = mt[0] * (w[1] * vb[2] - w[2] * vb[1])
        c[1] = mt[1] * (w[2] * vb[0] - w[0] * vb[2])
        c[2] = mt[2] * (w[0] * vb[1] - w[1] * vb[0])
        for i in range(3):
            qfrc_passive[d + i] += r[i, 0] * c[0] + r[i, 1] * c[1] + r[i, 2] * c[2]


class AddedMass:
    """Prepared once per model: the bodies, their dof addresses in `data.M` and their six terms.

    Args:
        model: the compiled model.
        bodies: (n,) body ids, each the child of a free joint.
        terms: (n, 6) body-frame added mass [x, y, z] kg, [roll, pitch, yaw] kg·m².
        geoms: (n,) the ellipsoid geom of each body, whose centre and axes must be the body frame's;
            None: not checked.

    Raises:
        ValueError: a body without a free joint, or an ellipsoid off the body frame.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        bodies: Sequence[int],
        terms: np.ndarray,
        geoms: Sequence[int] | None = None,
    ) -> None:
        self.bodies = np.asarray(bodies, dtype=int)
        self.terms = np.asarray(terms, dtype=float).reshape(len(self.bodies), 6)
        n = len(self.bodies)
        self.dof = np.zeros(n, dtype=int)
        for k, b in enumerate(self.bodies):
            jnt = int(model.body_jntadr[b])
            if jnt < 0 or model.body_jntnum[b] != 1 or model.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_FREE:
                raise ValueError(f"body {model.body(int(b)).name!r} has no single free joint")
            self.dof[k] = model.jnt_dofadr[jnt]
            if geoms is not None:
                g = int(geoms[k])
                if np.any(model.geom_pos[g] != 0.0) or np.any(model.geom_quat[g] != (1.0, 0.0, 0.0, 0.0)):
                    raise ValueError(f"geom {model.geom(g).name!r} is not centred on its body's frame")
        self.lin_adr = np.array(
            [[m_index(model, d + r, d + c) for r, c in _LOWER] for d in self.dof], dtype=int
        ).reshape(n, 6)
        self.rot_adr = np.array(
            [[m_index(model, d + 3 + r, d + 3 + r) for r in range(3)] for d in self.dof], dtype=int
        ).reshape(n, 3)

        # load (or compile) the kernel now, on scratch arrays: a run's first tick does not pay for it
        _add_terms(
            np.zeros((model.nbody, 9)), np.zeros(model.nv), np.zeros(3), np.zeros(model.nC),
            np.zeros(model.nv), self.bodies, self.dof, self.lin_adr, self.rot_adr, self.terms,
        )  # fmt: skip

    def add(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Add the terms to `data.M` and the frame correction to `data.qfrc_passive` (after mj_step1)."""
        _add_terms(
            data.xmat, data.qvel, model.opt.wind, data.M, data.qfrc_passive,
            self.bodies, self.dof, self.lin_adr, self.rot_adr, self.terms,
        )  # fmt: skip

    def step(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """One physics step (`mj_step`'s stages) with the added mass in the dynamics."""
        mujoco.mj_step1(model, data)
        self.add(model, data)
        mujoco.mj_factorM(model, data)
        mujoco.mj_projectConstraint(model, data)
        mujoco.mj_step2(model, data)

    def stepper(self, model: mujoco.MjModel, data: mujoco.MjData) -> Callable[[], None]:
        """`step` for this one (model, data), with MuJoCo's arrays and the kernel's compiled entry looked
        up once: ~2 µs less per physics step, for loops that step the same data many times."""
        args = (
            data.xmat, data.qvel, model.opt.wind, data.M, data.qfrc_passive,
            self.bodies, self.dof, self.lin_adr, self.rot_adr, self.terms,
        )  # fmt: skip
        add = bind(_add_terms, *args)
        step1, factor, project, step2 = (
            mujoco.mj_step1,
            mujoco.mj_factorM,
            mujoco.mj_projectConstraint,
            mujoco.mj_step2,
        )

        def step() -> None:
            step1(model, data)
            add(*args)
            factor(model, data)
            project(model, data)
            step2(model, data)

        return step


def scene_terms(scene: Scene, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """(4, 6) the vehicles' and (6,) the payload's body-frame added mass: the scenario's override, or
    `reference.hydro.added_mass` of the hull ellipsoid at the water's density."""
    model, rho = scene.model, sc.water.density_kg_m3
    hulls = scene.collision_geoms
    veh = np.array([added_mass(model.geom_size[g], rho) for g in hulls[:N_VEHICLES]])
    if sc.vehicle.added_mass:
        veh[:] = np.asarray(sc.vehicle.added_mass)
    pay = added_mass(model.geom_size[hulls[-1]], rho)
    if sc.payload.added_mass:
        pay = np.asarray(sc.payload.added_mass, dtype=float)
    return veh, pay


def for_scene(scene: Scene, sc: Scenario) -> AddedMass:
    """The `AddedMass` of a scene's four vehicles and its payload (`water.added_mass`)."""
    model = scene.model
    hulls = scene.collision_geoms
    for g in hulls:
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            raise ValueError(f"hull geom {model.geom(int(g)).name!r} is not an ellipsoid")
    veh, pay = scene_terms(scene, sc)
    bodies = [*scene.vehicle_bodies.tolist(), int(scene.payload_body)]
    return AddedMass(model, bodies, np.vstack([veh, pay[None, :]]), geoms=hulls.tolist())


EXPORT_NOTE = (
    "uuvtransport: MuJoCo's dynamics has no anisotropic added mass (a body's mass is one scalar, a free "
    "joint's linear dofs are world-aligned, and joint armature is one value per joint), so this file "
    "cannot make MuJoCo apply it. Each hull's six body-frame terms [x, y, z kg; roll, pitch, yaw kg m^2] "
    "are carried as <custom> numeric 'added_mass:BODY'; uuvtransport puts them into the mass matrix every "
    "step (uuvtransport/sim/added_mass.py). Plain MuJoCo stepping this file runs without added mass."
)


def export_terms(spec: mujoco.MjSpec, scene: Scene, sc: Scenario) -> None:
    """Add each hull's six added-mass terms to `spec` as custom numeric data `added_mass:BODY` (the
    form MJCF can carry; see EXPORT_NOTE for what MuJoCo itself cannot express)."""
    veh, pay = scene_terms(scene, sc)
    bodies = [*scene.vehicle_bodies.tolist(), int(scene.payload_body)]
    for b, terms in zip(bodies, [*veh, pay], strict=True):
        spec.add_numeric(name=f"added_mass:{scene.model.body(b).name}", data=[float(v) for v in terms])
