"""Cross-checks against independent codes: `uuvtransport validate --crosscheck [--fast] [--json FILE]`.

Needs the optional extra `crosscheck` (`pip install '.[crosscheck]' -c constraints.txt`: MoorDyn and
Capytaine). Each row is validate's `Case`: the project's figure ("simulated") against the other code's
("expected"), at the shipped timestep and at a half and a quarter of it (docs/validation.md, "Cross-checks").

**MoorDyn** (MoorDyn-C, the lumped-mass mooring-line code, through its Python wrapper) on the issue's line
(LINE: 2.5 m, 4 mm, EA 25 kN, C 150 N·s, 0.1 kg/m, 20 segments, C_dn 1.2, C_an 1, C_dt and C_at 0 in
both codes) between a fixed anchor A and an end B moved as prescribed, in still water, tension at A.
MoorDyn integrates with RK2 at MOORDYN_DT (its segments' damping C/ℓ on a 12 g node needs a step of
microseconds), B's motion given to it per coupling step as in its own Lowe & Langley test. The project's
line is `add_segmented_cable` with `cable_line.LineTerms`, B a heavy body whose velocity is set each step.

- moordyn_statics: the line hanging at span 0.8 L, settled (the project's from MoorDyn's static shape,
  SETTLE_S): mid-span sag, the tension at A, and the shape (the largest distance between the two codes'
  nodes, expected 0 m, absolute band).
- moordyn_pull: from the line settled at span PULL_FROM·L, B pulled along the span at 0.5 m/s for
  PULL_TIME, until the line is 0.8 % longer than L, then held: the peak tension at A (band 10 %: the
  issue's), and the RMS difference of the two tension histories over the run, over MoorDyn's peak
  (expected 0, band 5 %). MoorDyn's history (every MOORDYN_COUPLING_DT) is read at the project's
  reading times, each step's θ-point (`LineTerms.after`), so that both peaks are taken at the same instants.
- moordyn_pull no hydrodynamics (not in --fast): the same pull with C_dn = C_an = 0 in both codes: the
  peak (band 10 %).
- moordyn_oscillation (not in --fast): B oscillating along the span, 0.15 m amplitude, 2 s period, from
  span 0.8 L, ramped in over one period: the tension amplitude over the second period (band 10 %), its
  mean (band 2 %) and the RMS difference over the second period, over MoorDyn's amplitude (band 10 %),
  MoorDyn's history read at the project's reading times as for the pull.

**Capytaine** (BEM, potential flow): the hull's and the payload's added mass from the data file
`uuvtransport/data/capytaine_added_mass.json` (scripts/capytaine_added_mass.py regenerates it; the
suite does not mesh): the project's (reference.hydro, Lamb's ellipsoid) against Capytaine's, extrapolated
to zero panel size from its two finest meshes (`extrapolated`; the finest alone is 1.5 % off, the error
halving with each fourfold panel count), band 1 %; absolute, 1e-3 of the body's largest term, where
Capytaine's value is below that (a prolate hull's roll).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import mujoco
import numpy as np

from uuvtransport.config.schema import CableConfig, Scenario, load_scenario
from uuvtransport.io import safe
from uuvtransport.model import names
from uuvtransport.model.scene import GRAVITY, add_segmented_cable, place_cable
from uuvtransport.reference.hydro import added_mass
from uuvtransport.sim import cable_line
from uuvtransport.validation.table import AXES, Case, row, to_json, to_markdown

__all__ = ["LINE", "MOORDYN_DT", "missing", "moordyn_line", "mujoco_line", "run_cases", "main"]

LINE = CableConfig(
    length_m=2.5,
    diameter_m=0.004,
    axial_stiffness_n=25e3,
    axial_damping_ns=150.0,
    mass_per_m_kg=0.1,
    segments=20,
    breaks_on_overload=False,
)
HYDRO = {"cdn": 1.2, "cdt": 0.0, "can": 1.0, "cat": 0.0}  # both codes' (MoorDyn's Cd, CdAx, Ca, CaAx)
MOORDYN_DT = 4e-6  # s: RK2 is stable below ~5e-6 s on this line (4·C/ℓ / (μℓ) · dt < 2)
MOORDYN_COUPLING_DT = 1.0 / 2240.0  # s: B's motion and the tension samples
DEPTH = 10.0  # m below MoorDyn's free surface (no waves, no current): fully submerged
SPAN0 = 0.8  # the statics' and the oscillation's span / L
PULL_SPEED = 0.5  # m/s
PULL_STRAIN = 0.008
PULL_TIME = 0.3  # s: 42 shipped steps, so that the pull ends on a step at every step tried
PULL_FROM = 1.0 + PULL_STRAIN - PULL_SPEED * PULL_TIME / LINE.length_m  # the starting span / L (0.948)
OSC_AMPLITUDE, OSC_PERIOD = 0.15, 2.0  # m, s
SETTLE_S = 3.0  # the project's line settles from MoorDyn's static shape for this long
STILL_S = 0.5  # the statics' run with B held


def missing() -> list[str]:
    """The cross-check extra's packages that do not import here."""
    out = []
    for mod in ("moordyn", "capytaine"):
        try:
            __import__(mod)
        except ImportError:
            out.append(mod)
    return out


# ---------------------------------------------------------------------------------------------- MoorDyn


def _moordyn_input(line: CableConfig, span: float, rho: float, hydro: dict[str, float]) -> str:
    return f"""--------------------- MoorDyn Input File ------------------------------------
uuvtransport cross-check: one line, a fixed anchor (point 1) and a coupled end (point 2)
---------------------- LINE TYPES ----------------------------------------------
TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)
line {line.diameter_m!r} {line.mass_per_m_kg!r} {line.axial_stiffness_n!r} {line.axial_damping_ns!r} 0 \
{hydro["cdn"]!r} {hydro["can"]!r} {hydro["cdt"]!r} {hydro["cat"]!r}
---------------------- POINTS ---------------------------------------------------
ID Attachment X Y Z Mass Volume CdA Ca
(#) (word/ID) (m) (m) (m) (kg) (m^3) (m^2) (-)
1 Fixed {-span / 2!r} 0 {-DEPTH!r} 0 0 0 0
2 Coupled {span / 2!r} 0 {-DEPTH!r} 0 0 0 0
---------------------- LINES -----------------------------------------------------
ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs
(#) (name) (#) (#) (m) (-) (-)
1 line 1 2 {line.length_m!r} {line.segments} -
---------------------- OPTIONS ---------------------------------------------------
0 writeLog
{MOORDYN_DT!r} dtM
{rho!r} WtrDnsty
{GRAVITY!r} g
{10 * DEPTH!r} WtrDpth
rk2 tScheme
1 disableOutput
1 disableOutTime
------------------------- need this line ----------------------------------------
"""


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """MoorDyn-C writes its banner and its progress to the process's stdout (file descriptor 1, not
    Python's sys.stdout): send it to /dev/null while it runs."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def moordyn_line(
    span: float,
    motion: Callable[[float], np.ndarray],
    duration: float,
    rho: float,
    hydro: dict[str, float],
    line: CableConfig = LINE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MoorDyn's line from its static shape at `span`, end B moved by `motion(t)` (3,) m from its start
    for `duration` s. Returns (nodes (n+1, 3) m of the static shape, relative to B's start; times (k,) s;
    the tension at A (k,) N: the first segment's, EA·(ℓ − ℓ0)/ℓ0 clamped at 0 plus C·ℓ̇/ℓ0, MoorDyn's
    own law, from its nodes)."""
    import moordyn

    n, l0 = line.segments, line.length_m / line.segments
    with tempfile.TemporaryDirectory() as tmp, _quiet():
        path = os.path.join(tmp, "line.txt")
        Path(path).write_text(_moordyn_input(line, span, rho, hydro))
        system = moordyn.Create(path)
        try:
            moordyn.SetVerbosity(system, moordyn.LEVEL_NONE)
            mline, point = moordyn.GetLine(system, 1), moordyn.GetPoint(system, 2)
            b0 = np.array(moordyn.GetPointPos(point))
            moordyn.Init(system, list(b0), [0.0, 0.0, 0.0])
            nodes = np.array([moordyn.GetLineNodePos(mline, i) for i in range(n + 1)]) - b0

            def tension() -> float:
                a, b = (np.array(moordyn.GetLineNodePos(mline, i)) for i in (0, 1))
                va, vb = (np.array(moordyn.GetLineNodeVel(mline, i)) for i in (0, 1))
                r = b - a
                ln = float(np.linalg.norm(r))
                rate = float(r @ (vb - va)) / ln
                return max(line.axial_stiffness_n * (ln - l0) / l0, 0.0) + line.axial_damping_ns * rate / l0

            dt = MOORDYN_COUPLING_DT
            steps = int(round(duration / dt))
            times, out = np.arange(1, steps + 1) * dt, np.empty(steps)
            x = b0.copy()
            for k in range(steps):
                nxt = b0 + motion((k + 1) * dt)
                moordyn.Step(system, list(x), list((nxt - x) / dt), k * dt, dt)
                x = nxt
                out[k] = tension()
        finally:
            moordyn.Close(system)
    return nodes, times, out


# ---------------------------------------------------------------------------------------------- MuJoCo


def mujoco_line(
    sc: Scenario, dt: float, span: float, hydro: dict[str, float], line: CableConfig = LINE
) -> tuple[mujoco.MjModel, mujoco.MjData, Callable[[], None]]:
    """The project's line between a world site A at (−span/2, 0, 0) and B on a 1e6 kg body on three
    slide joints (dofs 0-2) at (span/2, 0, 0), in the scenario's water (no current), laid as a V."""
    spec = mujoco.MjSpec()
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.worldbody.add_site(name="a", pos=[-span / 2, 0.0, 0.0])
    drive = spec.worldbody.add_body(
        name="b", pos=[span / 2, 0.0, 0.0], mass=1e6, inertia=[1e6] * 3, gravcomp=1.0
    )
    for axis in np.eye(3):
        drive.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis.tolist())
    drive.add_site(name="b", pos=[0.0, 0.0, 0.0])
    # the line runs from B (node 0) to A (node n): the hook segment's sensor reads the tension at A
    add_segmented_cable(spec, "line", "tension", "b", "a", line, sc.water.density_kg_m3)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    place_cable(model, data, "line", line.segments, line.length_m)
    mujoco.mj_forward(model, data)
    terms = cable_line.LineTerms(model, ["line"], line, sc.water.density_kg_m3, coef=hydro)
    return model, data, cable_line.stepper(model, data, [terms])


def _set_nodes(model: mujoco.MjModel, data: mujoco.MjData, world: np.ndarray) -> None:
    """Put the line's nodes at `world` (n+1, 3), at rest."""
    prev = np.zeros(3)
    for k, p in enumerate(world):
        jnt = model.joint(names.cable_node_joints("line", k)[0])
        adr, dof = int(jnt.qposadr[0]), int(jnt.dofadr[0])
        data.qpos[adr : adr + 3] = p - prev
        data.qvel[dof : dof + 3] = 0.0
        prev = p
    mujoco.mj_forward(model, data)


def _mujoco_run(
    sc: Scenario,
    dt: float,
    span: float,
    hydro: dict[str, float],
    shape: np.ndarray,
    motion: Callable[[float], np.ndarray],
    duration: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The project's line started from `shape` (n+1, 3), m relative to B (MoorDyn's static shape,
    node 0 at A), settled SETTLE_S with B held, then B moved by `motion`. Returns (the settled nodes
    (n+1, 3) relative to B, A first; times (k,) s, each step's θ-point; the tension at A (k,) N)."""
    model, data, step = mujoco_line(sc, dt, span, hydro)
    b = data.site_xpos[model.site("b").id].copy()
    _set_nodes(model, data, (shape + b)[::-1])  # MoorDyn's node 0 is at A, ours at B
    for _ in range(int(round(SETTLE_S / dt))):
        data.qvel[:3] = 0.0
        step()
    n = LINE.segments
    settled = (
        np.array([data.xpos[model.body(names.cable_node("line", k)).id] for k in range(n + 1)])[::-1] - b
    )
    x0 = data.qpos[:3].copy()
    steps = int(round(duration / dt))
    # the sensor reads the tension applied over each step, at its θ-point (`LineTerms.after`)
    times, out = (np.arange(steps) + cable_line.THETA) * dt, np.empty(steps)
    for k in range(steps):
        data.qvel[:3] = (x0 + motion((k + 1) * dt) - data.qpos[:3]) / dt
        step()
        out[k] = data.sensordata[0]
    return settled, times, out


def _sag(nodes: np.ndarray) -> float:
    """The depth of the line below its ends' chord at mid-span, m (nodes (n+1, 3), ends level)."""
    x, z = nodes[:, 0], nodes[:, 2]
    mid = 0.5 * (x[0] + x[-1])
    order = np.argsort(x)
    return float(0.5 * (z[0] + z[-1]) - np.interp(mid, x[order], z[order]))


def _at(t: np.ndarray, t_md: np.ndarray, ten_md: np.ndarray) -> np.ndarray:
    """MoorDyn's tension history (sampled every MOORDYN_COUPLING_DT) at the project's reading times t."""
    return np.interp(t, t_md, ten_md)


def _moordyn_cases(sc: Scenario, fast: bool) -> list[Case]:
    rho, L = sc.water.density_kg_m3, LINE.length_m
    dt0 = sc.sim.timestep_s
    steps = (dt0,) if fast else (dt0, dt0 / 2, dt0 / 4)
    rows: list[Case] = []
    still = lambda t: np.zeros(3)  # noqa: E731
    # statics, and the shape every run starts from: the mean tension over the last half of STILL_S
    # (MoorDyn's static solve leaves a transient of 1 % in the first 0.1 s)
    shape0, t_md, ten_md = moordyn_line(SPAN0 * L, still, STILL_S, rho, HYDRO)
    ten0 = float(ten_md[t_md >= STILL_S / 2].mean())
    for dt in steps:
        settled, t, ten = _mujoco_run(sc, dt, SPAN0 * L, HYDRO, shape0, still, STILL_S)
        gap = float(np.max(np.linalg.norm(settled - shape0, axis=1)))
        rows += [
            row("moordyn_statics", "mid-span sag, m (span 0.8 L)", _sag(settled), _sag(shape0), 0.01, dt),
            row(
                "moordyn_statics",
                "tension at the anchor, N",
                float(ten[t >= STILL_S / 2].mean()),
                ten0,
                0.01,
                dt,
            ),
            row("moordyn_statics", "shape: largest node distance, m", gap, 0.0, 0.005, dt),
        ]
    # the sudden pull, both codes' tensions compared at the project's reading times
    travel = PULL_SPEED * PULL_TIME
    pull = lambda t: np.array([min(PULL_SPEED * t, travel), 0.0, 0.0])  # noqa: E731
    duration = PULL_TIME + 0.1
    shape, t_md, ten_md = moordyn_line(PULL_FROM * L, pull, duration, rho, HYDRO)
    for dt in steps:
        _, t, ten = _mujoco_run(sc, dt, PULL_FROM * L, HYDRO, shape, pull, duration)
        ref = _at(t, t_md, ten_md)
        what = f"(from {PULL_FROM:.3g} L at {PULL_SPEED:g} m/s to {100 * PULL_STRAIN:g} % strain)"
        rows += [
            row("moordyn_pull", f"peak tension at the anchor, N {what}", ten.max(), ref.max(), 0.10, dt),
            row(
                "moordyn_pull",
                "shape: RMS tension difference / MoorDyn's peak",
                float(np.sqrt(np.mean((ten - ref) ** 2))) / ref.max(),
                0.0,
                0.05,
                dt,
            ),
        ]
    if fast:
        return rows
    # the same pull with no drag and no added mass in either code (the issue measured the old chain
    # 50 % above this MoorDyn line): what is left is the line's own inertia and its law
    bare = {"cdn": 0.0, "cdt": 0.0, "can": 0.0, "cat": 0.0}
    shape, t_md, ten_md = moordyn_line(PULL_FROM * L, pull, duration, rho, bare)
    for dt in steps:
        _, t, ten = _mujoco_run(sc, dt, PULL_FROM * L, bare, shape, pull, duration)
        ref = _at(t, t_md, ten_md)
        rows.append(
            row(
                "moordyn_pull no hydrodynamics",
                "peak tension at the anchor, N",
                ten.max(),
                ref.max(),
                0.10,
                dt,
            )
        )
    # the oscillating end
    w = 2.0 * math.pi / OSC_PERIOD

    def osc(t: float) -> np.ndarray:
        f = min(t / OSC_PERIOD, 1.0)
        f = f * f * f * (6.0 * f * f - 15.0 * f + 10.0)  # MoorDyn's test ramp: smooth in and at rest at 0
        return np.array([f * OSC_AMPLITUDE * math.sin(w * t), 0.0, 0.0])

    duration = 2.0 * OSC_PERIOD
    _, t_md, ten_md = moordyn_line(SPAN0 * L, osc, duration, rho, HYDRO)
    for dt in steps:
        _, t, ten = _mujoco_run(sc, dt, SPAN0 * L, HYDRO, shape0, osc, duration)
        keep = t >= OSC_PERIOD
        ref = _at(t[keep], t_md, ten_md)
        amp_md = 0.5 * float(np.ptp(ref))
        what = f"({OSC_AMPLITUDE:g} m, {OSC_PERIOD:g} s period, span 0.8 L)"
        rows += [
            row(
                "moordyn_oscillation",
                f"tension amplitude, N {what}",
                0.5 * float(np.ptp(ten[keep])),
                amp_md,
                0.10,
                dt,
            ),
            row(
                "moordyn_oscillation", "mean tension, N", float(ten[keep].mean()), float(ref.mean()), 0.02, dt
            ),
            row(
                "moordyn_oscillation",
                "shape: RMS tension difference / MoorDyn's amplitude",
                float(np.sqrt(np.mean((ten[keep] - ref) ** 2))) / amp_md,
                0.0,
                0.10,
                dt,
            ),
        ]
    return rows


# ------------------------------------------------------------------------------------------- Capytaine

CAPYTAINE_DATA = Path(__file__).resolve().parent.parent / "data" / "capytaine_added_mass.json"


def capytaine_data() -> dict:
    """The cached Capytaine results (scripts/capytaine_added_mass.py)."""
    return json.loads(CAPYTAINE_DATA.read_text())


def extrapolated(meshes: list[dict]) -> np.ndarray:
    """(6,) Richardson's extrapolation of the two finest meshes' added mass to zero panel size, the
    error taken as first order in the panel size (∝ panels^-1/2: the file's three meshes show it)."""
    (n1, a1), (n2, a2) = ((m["panels"], np.asarray(m["added_mass"])) for m in meshes[-2:])
    r = math.sqrt(n2 / n1)  # the panel size's ratio
    return a2 + (a2 - a1) / (r - 1.0)


def _capytaine_cases(sc: Scenario) -> list[Case]:
    data = capytaine_data()
    rows = []
    for kind, body in data["bodies"].items():
        finest = body["meshes"][-1]
        theirs = extrapolated(body["meshes"]) * sc.water.density_kg_m3 / data["rho_kg_m3"]
        ours = added_mass(np.asarray(body["semi_axes_m"]), sc.water.density_kg_m3)
        for k in range(6):
            unit = "kg" if k < 3 else "kg·m²"
            scale = float(np.max(np.abs(theirs[:3] if k < 3 else theirs[3:])))  # of the same unit
            source = f"Capytaine {data['capytaine']}, extrapolated from {finest['panels']} panels"
            quantity = f"added mass, {unit} ({source})"
            small = abs(theirs[k]) < 1e-3 * scale
            rows.append(
                row(
                    f"capytaine {kind} {AXES[k]}",
                    quantity,
                    ours[k],
                    0.0 if small else theirs[k],
                    1e-3 * scale if small else 0.01,
                    0.0,
                )
            )
    return rows


def run_cases(fast: bool = False, scenario: str = "single_lift") -> list[Case]:
    """Every cross-check row (fast: the shipped timestep only, no oscillation)."""
    sc = load_scenario(scenario)
    sc = dataclasses.replace(sc, water=dataclasses.replace(sc.water, current_m_s=(0.0, 0.0, 0.0)))
    return _capytaine_cases(sc) + _moordyn_cases(sc, fast)


def main(fast: bool = False, json_path: str | None = None, md_path: str | None = None) -> int:
    """The cross-checks alone: run, print the table, write the reports (atomically); 0 when every row
    passes, else 1. `uuvtransport validate --crosscheck` runs them with the other families instead."""
    rows = run_cases(fast=fast)
    table = to_markdown(rows)
    print(table, end="")
    if json_path:
        safe.write_text(json_path, json.dumps({"cases": json.loads(to_json(rows, {}))["cases"]}, indent=1))
    if md_path:
        safe.write_text(md_path, table)
    failed = [r for r in rows if not r.passed]
    print(f"{len(rows) - len(failed)}/{len(rows)} cross-check rows passed")
    return 0 if not failed else 1
