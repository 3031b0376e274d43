"""The hydrodynamics and the implicit stiffness of cables with mass, added in the staged physics step.

A cable with segments (`model.scene.add_segmented_cable`) is MoorDyn's lumped-mass line: n − 1 point
nodes on world-aligned slide joints, each the child of the one before, joined by n tension-only
Kelvin–Voigt segments. MuJoCo carries the nodes' mass, their buoyancy (gravcomp) and the segments'
law (actuator bias). This module adds, after `mj_step1` and before `mj_factorM`:

1. **Morison drag** on node k, with the water's current u_w (`opt.wind`), the node's velocity v_k, its
   tangent q_k = unit(x_{k+1} − x_{k−1}) (MoorDyn's) and u = v_k − u_w split into u_t = (u·q)q and
   u_n = u − u_t: F_k = −½ρ d ℓ (C_dn |u_n| u_n + π C_dt |u_t| u_t) (C_dn on the frontal area d·ℓ,
   C_dt on the surface π d ℓ, as MoorDyn's Cd and CdAx). Into `qfrc_passive`; its velocity
   derivative B_k = ½ρdℓ (C_dn (|u_n| P + u_n u_nᵀ/|u_n|) + 2π C_dt |u·q| q qᵀ), P = I − q qᵀ, as h·B_k
   into the mass matrix, so that the drag is implicit (linearised backward Euler), as MuJoCo's own
   implicitfast treats damping.
2. **Added mass** A_k = ρ (π d²/4) ℓ (C_an P + C_at q qᵀ) (MoorDyn's node mass matrix less the node's
   own mass): into the mass matrix, so the water moving with the line is inertia, not a force from
   last step's acceleration.
3. **Implicit stiffness** of every taut segment between two nodes: h²·K, K = (EA/ℓ) r̂r̂ᵀ + (T/|r|)(I − r̂r̂ᵀ)
   (its axial and geometric stiffness, T its tension, r its chord), on the three dofs it owns (node
   k's offset from node k − 1): the linearly implicit Euler step of the segment's elastic force, which
   MuJoCo's integrators (implicit in velocity only) would otherwise take explicitly. MuJoCo's own
   implicit flex stiffness adds the same h²·K to M. The two end segments run to another body (a
   vehicle, the payload), with which a node shares no entry of M: only their geometric stiffness is
   added, on the node's side (it gives the end body nothing it does not have), and their axial
   stiffness stays explicit, stable while dt < 2·C/EA (the damping C/ℓ is implicit in MuJoCo's
   integrator; `config.schema` checks the step).

With the node k's absolute position x_k = Σ_{j≤k} q_j (q_j node j's joint position), each node term
G_k (3×3: A_k + h B_k + end-segment terms) enters every block (a, b) of M with a, b ≤ k, so block (a, b)
gets Σ_{k ≥ max(a,b)} G_k and the drag's generalised force on node a's dofs is Σ_{k≥a} F_k: suffix sums,
O(n²) per cable per step (the factorisation of the cable's dense 3(n−1) block costs O(n³)).

Use (the staged step; `sim/physics.py`'s order, with which it composes):

    mj_step1 -> LineTerms.add (and any other terms) -> mj_factorM -> mj_projectConstraint -> mj_step2

`stepper(model, data, terms)` is that step for any such terms (`physics.HydroStep`, `LineTerms`). Plain
`mj_step` on a model with cables with mass runs a line without drag or added mass, whose segments'
stiffness is explicit: unstable at the shipped step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import mujoco
import numpy as np
from numba import njit

from uuvtransport.config.schema import CableConfig, Scenario
from uuvtransport.kernels import bind
from uuvtransport.kernels.blas import matmul, matvec
from uuvtransport.model import names
from uuvtransport.model.scene import Scene, cable_segment
from uuvtransport.sim.physics import m_index

__all__ = ["MORISON", "LineTerms", "for_scene", "stepper", "Terms", "EXPORT_NOTE"]

EXPORT_NOTE = (
    "uuvtransport: the cables are lumped-mass lines (cable.segments >= 2). This file carries their nodes' "
    "mass and buoyancy and their segments' tension law, but not the lines' Morison drag, their added mass "
    "or the implicit segment stiffness that uuvtransport adds every step (uuvtransport/sim/cable_line.py): "
    "plain MuJoCo stepping it runs the lines without water and with explicit stiffness, which is unstable "
    "at the scenario's timestep."
)

# The line's hydrodynamic coefficients (MoorDyn's Cd, CdAx, Ca, CaAx): a smooth cylinder in cross-flow
# at the line's Reynolds numbers (1e2-1e4: C_dn ≈ 1.2), skin friction along it (C_dt ≈ 0.008 on the
# surface π d ℓ, as mooring codes take for synthetic rope), the potential-flow added mass of a circle
# across the line (C_an = 1) and none along it.
MORISON = {"cdn": 1.2, "cdt": 0.008, "can": 1.0, "cat": 0.0}
PIN_WEIGHT_SCALE = 1e-4  # on the end nodes' `body_invweight0`, `dof_invweight0`: see LineTerms
THETA = 0.75  # where in the step the line's forces are taken: 1 backward Euler, 1/2 the midpoint
# Newton iterations of each step's prediction: 2-4 reach 1e-12 m/s where the line is taut; with 6, and
# θ = 0.6, a drag-free sinking line (diameter 1e-300 m) diverged in single_lift
NEWTON_ITERATIONS = 10


class Terms(Protocol):
    """What the staged step calls after `mj_step1`: in place on `data.M` and `data.qfrc_passive`
    (`physics.HydroStep`, `LineTerms`)."""

    def add(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...


@njit(cache=True)
def _solve33(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a⁻¹ b for a (3, 3) and b (3, k), by Cramer's rule (a is symmetric positive definite here)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    inv = np.empty((3, 3))
    inv[0, 0] = c00
    inv[1, 0] = c01
    inv[2, 0] = c02
    inv[0, 1] = a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]
    inv[1, 1] = a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]
    inv[2, 1] = a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]
    inv[0, 2] = a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]
    inv[1, 2] = a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]
    inv[2, 2] = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    out = np.empty((3, b.shape[1]))
    matmul(inv / det, b, out)
    return out


@njit(cache=True)
def _segments(
    h: float,
    law: np.ndarray,
    x: np.ndarray,
    w: np.ndarray,
    force: np.ndarray,
    gs: np.ndarray,
    ten: np.ndarray,
) -> None:
    """At positions x (n+1, 3) and velocities w (n+1, 3) of one cable's nodes: each segment's tension
    ten (n,), N, its force on its far node force (n, 3) (−T·e: minus on the near node), and gs (n, 3, 3)
    the derivative of minus that force by the segment's relative velocity within a step of h:
    h·(EA/ℓ e eᵀ + T/|r| (I − e eᵀ)) + C/ℓ e eᵀ where taut (else 0). law (n, 3): −EA, −EA/ℓ, −C/ℓ."""
    for s in range(law.shape[0]):
        e = x[s + 1] - x[s]
        el = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        if el > 0.0:
            e /= el
        rate = 0.0
        for i in range(3):
            rate += e[i] * (w[s + 1, i] - w[s, i])
        t = law[s, 0] - law[s, 1] * el - law[s, 2] * rate
        if t < 0.0 or el <= 0.0:
            t = 0.0
        ten[s] = t
        kax, cax = -law[s, 1], -law[s, 2]
        for i in range(3):
            force[s, i] = -t * e[i]
            for j in range(3):
                if t > 0.0:
                    p = (1.0 if i == j else 0.0) - e[i] * e[j]
                    gs[s, i, j] = h * (kax * e[i] * e[j] + t / el * p) + cax * e[i] * e[j]
                else:
                    gs[s, i, j] = 0.0


@njit(cache=True)
def _nodes(
    h: float,
    rho: float,
    wind: np.ndarray,
    coef: np.ndarray,
    geom: np.ndarray,
    x: np.ndarray,
    w: np.ndarray,
    drag: np.ndarray,
    gb: np.ndarray,
    am: np.ndarray,
) -> None:
    """At one cable's node positions x (n+1, 3), velocities w (n+1, 3): each node's Morison drag
    drag (n+1, 3), N, its derivative by the node's velocity gb (n+1, 3, 3) (B, positive), and its added
    mass am (n+1, 3, 3), kg (the module's doc). coef: C_dn, C_dt, C_an, C_at; geom: d, ℓ."""
    d, ell = geom[0], geom[1]
    cdn, cdt, can, cat = coef[0], coef[1], coef[2], coef[3]
    nn = x.shape[0]
    for k in range(nn):
        # the node's tangent and length of line, MoorDyn's: the chord of its neighbours, and half a
        # segment at either end
        lo, hi = max(k - 1, 0), min(k + 1, nn - 1)
        q = x[hi] - x[lo]
        qn = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2])
        if qn > 0.0:
            q /= qn
        share = 0.5 if (k == 0 or k == nn - 1) else 1.0
        kd = 0.5 * rho * d * ell * share
        ka = rho * math.pi * d * d / 4.0 * ell * share
        u = w[k] - wind
        ut = u[0] * q[0] + u[1] * q[1] + u[2] * q[2]
        un = u - ut * q
        unm = math.sqrt(un[0] * un[0] + un[1] * un[1] + un[2] * un[2])
        for i in range(3):
            drag[k, i] = -kd * (cdn * unm * un[i] + math.pi * cdt * abs(ut) * ut * q[i])
            for j in range(3):
                p = (1.0 if i == j else 0.0) - q[i] * q[j]
                b = cdn * unm * p + 2.0 * math.pi * cdt * abs(ut) * q[i] * q[j]
                if unm > 0.0:
                    b += cdn * un[i] * un[j] / unm
                gb[k, i, j] = kd * b
                am[k, i, j] = ka * (can * p + cat * q[i] * q[j])


@njit(cache=True)
def _line_terms(
    h: float,
    rho: float,
    wind: np.ndarray,
    gravity: np.ndarray,
    coef: np.ndarray,
    geom: np.ndarray,
    xpos: np.ndarray,
    qvel: np.ndarray,
    biasprm: np.ndarray,
    body_mass: np.ndarray,
    body_gravcomp: np.ndarray,
    mass: np.ndarray,
    qfrc_passive: np.ndarray,
    bodies: np.ndarray,
    dof0: np.ndarray,
    acts: np.ndarray,
    madr: np.ndarray,
    iters: int,
    theta: float,
    tension: np.ndarray,
    hook: np.ndarray,
) -> None:
    """In place, for each cable: M += its nodes' added mass and the h·(derivatives) of its drag and
    segment forces, qfrc_passive += those forces linearised at the step's predicted end (the
    module's doc); tension (c,) out: each hook segment's tension there.

    bodies (c, n+1) node bodies; dof0 (c,) node 0's first dof; acts (c, n) segment actuators, tow
    end first (their biasprm[3:6] the law); madr (c, 3(n+1), 3(n+1)) addresses in `mass` of the lower
    triangle of each cable's block; iters: Newton iterations of the prediction.
    """
    nn = bodies.shape[1]
    ns = nn - 1
    x = np.empty((nn, 3))
    v = np.empty((nn, 3))
    w = np.empty((nn, 3))
    xs = np.empty((nn, 3))
    ws = np.empty((nn, 3))
    law = np.empty((ns, 3))
    force = np.empty((ns, 3))
    gs = np.empty((ns, 3, 3))
    ten = np.empty(ns)
    drag = np.empty((nn, 3))
    gb = np.empty((nn, 3, 3))
    am = np.empty((nn, 3, 3))
    weight = np.empty((nn, 3))
    # the block-tridiagonal Newton system of the interior nodes (the ends move with their pins)
    diag = np.empty((nn, 3, 3))
    res = np.empty((nn, 3))
    cp = np.empty((nn, 3, 3))
    rp = np.empty((nn, 3))
    prod33 = np.empty((3, 3))  # the matrix products' results (kernels.blas: OpenBLAS's order)
    prod3 = np.empty(3)
    for c in range(bodies.shape[0]):
        for s in range(ns):
            for i in range(3):
                law[s, i] = biasprm[acts[c, s], 3 + i]
        for k in range(nn):
            b = bodies[c, k]
            x[k] = xpos[b]
            for i in range(3):
                v[k, i] = qvel[dof0[c] + 3 * k + i] + (v[k - 1, i] if k > 0 else 0.0)
                weight[k, i] = body_mass[b] * (1.0 - body_gravcomp[b]) * gravity[i]
        # predict the step's end: backward Euler for the interior nodes, by Newton from w = v
        w[:] = v
        for _ in range(iters):
            for k in range(nn):
                for i in range(3):
                    xs[k, i] = x[k, i] + theta * h * w[k, i]
                    ws[k, i] = v[k, i] + theta * (w[k, i] - v[k, i])
            _segments(h, law, xs, ws, force, gs, ten)
            _nodes(h, rho, wind, coef, geom, xs, ws, drag, gb, am)
            for k in range(1, nn - 1):
                m = body_mass[bodies[c, k]]
                for i in range(3):
                    f = drag[k, i] + weight[k, i] + force[k - 1, i] - force[k, i]
                    r = -h * f
                    for j in range(3):
                        mk = am[k, i, j] + (m if i == j else 0.0)
                        r += mk * (w[k, j] - v[k, j])
                        diag[k, i, j] = mk + theta * h * (gb[k, i, j] + gs[k - 1, i, j] + gs[k, i, j])
                    res[k, i] = r
            # Thomas' algorithm: the off-diagonal blocks are −h·gs of the segment between
            step_max = 0.0
            for k in range(1, nn - 1):
                a = diag[k].copy()
                rr = res[k].copy()
                if k > 1:
                    # a −= (−θh gs[k−1]) cp[k−1]; rr −= (−θh gs[k−1]) rp[k−1]
                    tg = theta * h * gs[k - 1]
                    matmul(tg, cp[k - 1], prod33)
                    a += prod33
                    matvec(tg, rp[k - 1], prod3)
                    rr += prod3
                sol = _solve33(a, np.hstack((-theta * h * gs[k].copy(), rr.reshape(3, 1))))
                cp[k] = sol[:, :3]
                rp[k] = sol[:, 3]
            for k in range(nn - 2, 0, -1):
                dk = rp[k].copy()
                if k < nn - 2:
                    matvec(cp[k], rp[k + 1], prod3)
                    dk -= prod3
                rp[k] = dk
                for i in range(3):
                    w[k, i] -= dk[i]
                    step_max = max(step_max, abs(dk[i]))
            if step_max < 1e-12:
                break
        # linearise at the predicted end (x*, w*): the forces there, and the terms that carry them
        for k in range(nn):
            for i in range(3):
                xs[k, i] = x[k, i] + theta * h * w[k, i]
                ws[k, i] = v[k, i] + theta * (w[k, i] - v[k, i])
        _segments(h, law, xs, ws, force, gs, ten)
        _nodes(h, rho, wind, coef, geom, xs, ws, drag, gb, am)
        tension[c] = ten[ns - 1]
        # the tension the hook segment applies over the step is its law linearised at the prediction,
        # T* + e·θG·(u − u*) with the step's own relative velocity u (`LineTerms.after`): keep e, u*, θG
        el = xs[nn - 1] - xs[nn - 2]
        el /= max(math.sqrt(el[0] * el[0] + el[1] * el[1] + el[2] * el[2]), 1e-300)
        for i in range(3):
            hook[c, 0, i] = el[i]
            hook[c, 1, i] = w[nn - 1, i] - w[nn - 2, i]
            for j in range(3):
                hook[c, 2 + i, j] = theta * gs[ns - 1, i, j]
        # node terms reach the dofs of nodes 0..k (suffix sums); segment s − 1 (0-based) owns node s's
        for k in range(nn):
            for i in range(3):
                f = drag[k, i]
                for j in range(3):
                    f += theta * gb[k, i, j] * (w[k, j] - v[k, j])
                    am[k, i, j] += theta * h * gb[k, i, j]
                drag[k, i] = f
        for k in range(nn - 2, -1, -1):
            am[k] += am[k + 1]
            drag[k] += drag[k + 1]
        for a in range(nn):
            for i in range(3):
                f = drag[a, i]
                if a > 0:
                    f += force[a - 1, i]
                    for j in range(3):
                        f += theta * gs[a - 1, i, j] * ((w[a, j] - w[a - 1, j]) - (v[a, j] - v[a - 1, j]))
                qfrc_passive[dof0[c] + 3 * a + i] += f
                row = 3 * a + i
                for b in range(a + 1):
                    for j in range(3):
                        col = 3 * b + j
                        if col > row:
                            continue
                        val = am[a, i, j]
                        if a == b and a > 0:
                            val += theta * h * gs[a - 1, i, j]
                        mass[madr[c, row, col]] += val


class LineTerms:
    """Prepared once per model: the cables with mass `cables` (the names given to
    `add_segmented_cable`), all of `cable`'s segments, diameter and rest length, in water of density
    `rho`, kg/m³.

    Args:
        model: the compiled model.
        cables: the cables' names.
        cable: their common configuration (segments ≥ 2).
        rho: water density, kg/m³.
        coef: Morison coefficients (MORISON's keys, any subset); None: MORISON.
        rest_length_m: the rest length that sets each node's length of line (drag, added mass); None:
            cable.length_m.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        cables: Sequence[str],
        cable: CableConfig,
        rho: float,
        coef: dict[str, float] | None = None,
        rest_length_m: float | None = None,
    ) -> None:
        n = cable.segments
        if n < 2:
            raise ValueError("a cable with mass has at least 2 segments")
        co = {**MORISON, **(coef or {})}
        self.coef = np.array([co["cdn"], co["cdt"], co["can"], co["cat"]], dtype=float)
        length = cable.length_m if rest_length_m is None else rest_length_m
        self.geom = np.array([cable.diameter_m, length / n])
        self.rho = float(rho)
        c = len(cables)
        self.bodies = np.zeros((c, n + 1), dtype=np.int64)
        self.dof0 = np.zeros(c, dtype=np.int64)
        self.acts = np.zeros((c, n), dtype=np.int64)
        self.sensors = np.zeros(c, dtype=np.int64)
        self.madr = np.zeros((c, 3 * (n + 1), 3 * (n + 1)), dtype=np.int64)
        for ci, name in enumerate(cables):
            self.acts[ci] = [model.actuator(cable_segment(name, k, n)).id for k in range(1, n + 1)]
            hook = self.acts[ci, -1]
            found = [
                int(model.sensor_adr[i])
                for i in range(model.nsensor)
                if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_ACTUATORFRC
                and model.sensor_objid[i] == hook
            ]
            self.sensors[ci] = found[0] if found else -1
            dofs = []
            for k in range(n + 1):
                self.bodies[ci, k] = model.body(names.cable_node(name, k)).id
                dofs += [int(model.joint(j).dofadr[0]) for j in names.cable_node_joints(name, k)]
            if dofs != list(range(dofs[0], dofs[0] + 3 * (n + 1))):
                raise ValueError(f"cable {name!r}: its nodes' dofs are not contiguous")
            self.dof0[ci] = dofs[0]
            # the pins of the end nodes (`add_segmented_cable`): MuJoCo softens a constraint by
            # R = (1 − d)/d · its inverse weight, which for a node of grams lets a pin give by 0.6 mm under
            # 200 N (as much as an end segment stretches); PIN_WEIGHT_SCALE makes that 1e-4 as much
            for k in (0, n):
                b = self.bodies[ci, k]
                model.body_invweight0[b] *= PIN_WEIGHT_SCALE
                model.dof_invweight0[dofs[3 * k] : dofs[3 * k] + 3] *= PIN_WEIGHT_SCALE
            for row in range(3 * (n + 1)):
                for col in range(row + 1):
                    self.madr[ci, row, col] = m_index(model, dofs[row], dofs[col])
        self.tension = np.zeros(c)
        self.hook = np.zeros((c, 5, 3))  # per cable, of the hook segment: e, u*, θ·G (3 rows)
        self.hook_dof = self.dof0 + 3 * n  # its far node's three dofs: its relative velocity u
        self.iters = NEWTON_ITERATIONS
        self.theta = THETA
        # load (or compile) the kernel now, on a scratch data of the model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        _line_terms(*self._args(model, data))

    def _args(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
        return (
            float(model.opt.timestep), self.rho, model.opt.wind, model.opt.gravity, self.coef, self.geom,
            data.xpos, data.qvel, model.actuator_biasprm, model.body_mass, model.body_gravcomp, data.M,
            data.qfrc_passive, self.bodies, self.dof0, self.acts, self.madr, self.iters, self.theta,
            self.tension, self.hook,
        )  # fmt: skip

    def add(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Add the terms to `data.M` and `data.qfrc_passive` (after `mj_step1`)."""
        _line_terms(*self._args(model, data))

    def after(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """After `mj_step2`: each hook sensor reads the tension its segment applied over the step,
        T* + e·θG·(u − u*): the law at the step's θ-point (t + θh) linearised about the prediction u* of
        the segment's relative velocity, at the velocity u the step gave it. (The law of the step's end
        state would read the stretch of a stiff segment, micrometres, through MuJoCo's first-order
        position update: 6 % too large an amplitude at the shipped step, where this reads 0.2 %.)
        MuJoCo's actuator applies, and reads, nothing; a massless cable's sensor reads the step's start."""
        for c in range(len(self.sensors)):
            if self.sensors[c] < 0:
                continue
            e, u_pred, g = self.hook[c, 0], self.hook[c, 1], self.hook[c, 2:]
            dof = int(self.hook_dof[c])
            du = data.qvel[dof : dof + 3] - u_pred
            data.sensordata[self.sensors[c]] = max(0.0, float(self.tension[c] + e @ (g @ du)))

    def bound(self, model: mujoco.MjModel, data: mujoco.MjData) -> Callable[[], None]:
        """`add` for this one (model, data), its arrays and the kernel's compiled entry looked up once.
        The timestep is read now: a model whose `opt.timestep` changes needs a new one."""
        args = self._args(model, data)
        kernel = bind(_line_terms, *args)

        def add() -> None:
            kernel(*args)

        return add


def for_scene(scene: Scene, sc: Scenario) -> LineTerms | None:
    """The `LineTerms` of a scene's four cables, or None when they are massless (segments = 0)."""
    if not sc.cable.segments:
        return None
    cables = [names.cable_tendon(i) for i in range(names.N_VEHICLES)]
    return LineTerms(scene.model, cables, sc.cable, sc.water.density_kg_m3)


def stepper(model: mujoco.MjModel, data: mujoco.MjData, terms: Sequence[Terms]) -> Callable[[], None]:
    """One physics step with `terms` added between `mj_step1` and `mj_factorM`, and their `after` (if
    any) run after `mj_step2` (the module's doc), as a function of nothing, for loops that step the
    same data many times."""
    adds = [t.bound(model, data) if hasattr(t, "bound") else (lambda t=t: t.add(model, data)) for t in terms]
    afters = [(lambda t=t: t.after(model, data)) for t in terms if hasattr(t, "after")]
    step1, factor, project, step2 = (
        mujoco.mj_step1,
        mujoco.mj_factorM,
        mujoco.mj_projectConstraint,
        mujoco.mj_step2,
    )

    def step() -> None:
        step1(model, data)
        for add in adds:
            add()
        factor(model, data)
        project(model, data)
        step2(model, data)
        for after in afters:
            after()

    return step
