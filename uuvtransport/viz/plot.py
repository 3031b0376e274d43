"""Paper-style figures (PNG, SVG, PDF) of a run's log: paths, edge errors, inputs, adaptation, tensions.

Every time plot shades the formation's reconfiguration windows (where the desired scale changes,
`analysis.reconfiguring`, the same ticks the summary leaves out of its settling figures) and
marks the scenario's events (and errors: breaks, contacts) from the log's events topic.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.analysis import reconfiguring
from uuvtransport.config.schema import Scenario
from uuvtransport.io import safe
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.io.scenario import read_scenario
from uuvtransport.model import names
from uuvtransport.model.scene import superquadric_mesh
from uuvtransport.viz.overlay import notable_event
from uuvtransport.viz.style import EVENT_HEX, PAYLOAD_HEX, RECONFIG_HEX, VEHICLE_HEX

__all__ = ["FIGURES", "FORMATS", "TimeMarks", "available_figures", "make_figure", "plot", "time_marks"]

# figure file stem -> what it shows (the paper's figure it mirrors)
FIGURES: dict[str, str] = {
    "trajectory_3d": "3-D paths of vehicles and payload among the obstacles, formation snapshots (Fig. 8)",
    "trajectory_xy": "the same seen from above (Fig. 9)",
    "edge_errors": "formation edge errors e_ij(t) (Fig. 10)",
    "control_inputs": "control inputs τ̄ per vehicle and axis (Fig. 11)",
    "nn_weights": "norms of the NN weights ‖Ŵ‖ per vehicle (Fig. 12)",
    "phi_hat": "adapted parameters ϕ̂ of UUV 1 (Fig. 13)",
    "disturbance": "disturbance estimate vs true value at the hand points (Fig. 14-15)",
    "tensions": "cable tensions with slack intervals shaded (not in the paper)",
    # runs with sensing on only (`uuvtransport.sensing`); a log without it skips them silently
    "navigation": "the fleet's estimate against the truth, seen from above and in height (not in the paper)",
    "navigation_error": "navigation error per vehicle, position and heading, with the filter's 1σ",
    "link_age": "age of each vehicle's news of its neighbours and the payload over the acoustic links",
}
SENSING_FIGURES = ("navigation", "navigation_error", "link_age")
FORMATS = ("png", "svg", "pdf")
_DPI = 150
_SNAPSHOT_EVERY_S = 5.0  # formation snapshots on the trajectory figures
_VEHICLE_COLORS = VEHICLE_HEX
_PAYLOAD_COLOR = PAYLOAD_HEX
_AXES = (("surge", "N"), ("pitch", "N·m"), ("yaw", "N·m"))


@dataclass(frozen=True)
class TimeMarks:
    """What every time plot marks.

    Attributes:
        reconfig: (start s, end s) windows where the formation reshapes (its scale changes, plus
            `analysis.RECONFIG_GRACE_S` after).
        events: (time s, short label) of the scenario's events and of error events (breaks, contacts).
    """

    reconfig: list[tuple[float, float]]
    events: list[tuple[float, str]]


def _event_label(msg: str) -> str:
    """A short label of a logged event line: 'event cable_break on cable/vehicle 2: …' -> 'cable_break 2'."""
    if msg.startswith("event "):
        head = msg[len("event ") :].split(":", 1)[0]
        return head.replace(" on cable/vehicle ", " ")
    return msg if len(msg) <= 28 else msg[:27] + "…"


def time_marks(record: RunRecord) -> TimeMarks:
    """The reconfiguration windows (from the logged formation scale) and the events to mark on time plots.

    Events marked: the scenario's events (logged as 'event ...') and error-level lines (a cable
    breaking, a contact); the routine slack/taut lines are left to the tension figure's shading, and
    the run's start and end lines (its status is in the summary) are not marked.
    """
    windows: list[tuple[float, float]] = []
    n = len(record.scale)
    if n:
        t = record.t[:n]
        dt = float(np.median(np.diff(t))) if n > 1 else 0.0
        for a, b in _intervals(reconfiguring(t, record.scale)):
            windows.append((float(t[a]), float(t[b]) + dt))
    events = [
        (float(when), _event_label(msg)) for when, level, msg in record.events if notable_event(level, msg)
    ]
    return TimeMarks(windows, events)


def _mark_time(axs: Any, marks: TimeMarks) -> None:
    """Shade the reconfiguration windows and draw the event lines on each time axes; label on the top one."""
    axs = list(np.atleast_1d(axs))
    for k, ax in enumerate(axs):
        for j, (a, b) in enumerate(marks.reconfig):
            label = "reconfiguring" if (k == 0 and j == 0) else None
            ax.axvspan(a, b, color=RECONFIG_HEX, alpha=0.22, lw=0, label=label, gid="reconfig")
        for j, (te, _) in enumerate(marks.events):
            ax.axvline(
                te,
                color=EVENT_HEX,
                lw=0.9,
                ls="--",
                label="event" if (k == 0 and j == 0) else None,
                gid="event",
            )
    top = axs[0]
    for te, text in marks.events:
        top.annotate(
            text,
            (te, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            rotation=90,
            va="top",
            ha="left",
            fontsize=6,
            color=EVENT_HEX,
        )


def available_figures(record: RunRecord) -> dict[str, str | None]:
    """For each figure of FIGURES: None if the log has its data, else why it is skipped."""
    no_ctrl = "the log has no /uuvtransport/control messages"
    no_nav = "the log has no /uuvtransport/navigation messages (sensing off)"
    return {
        "trajectory_3d": None,
        "trajectory_xy": None,
        "edge_errors": None if len(record.error) and len(record.edges) else "the log has no formation errors",
        "control_inputs": None if len(record.tau_bar) else no_ctrl,
        "nn_weights": None
        if record.w_hat_norm is not None
        else "the log has no w_hat_norm (no NN in the law)",
        "phi_hat": None if record.phi_hat is not None else "the log has no phi_hat (no adaptive parameters)",
        "disturbance": None
        if record.disturbance_estimate is not None
        else "the log has no disturbance_estimate (no estimator in the law)",
        "tensions": None if len(record.tension) else "the log has no /uuvtransport/cables messages",
        "navigation": None if record.sensing is not None and len(record.sensing.t) else no_nav,
        "navigation_error": None if record.sensing is not None and len(record.sensing.t) else no_nav,
        "link_age": None
        if record.sensing is not None and len(record.sensing.link_t)
        else "the log has no /uuvtransport/links messages (comms off)",
    }


def _figure(**kw: Any) -> Any:
    """A matplotlib Figure on the Agg canvas, without pyplot's global state."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def _section(size: np.ndarray, exponents: np.ndarray, n: int = 200) -> np.ndarray:
    """The obstacle's horizontal section through its centre, |x/a|^2α + |y/b|^2β = 1, as (n, 2) m."""
    th = np.linspace(0, 2 * np.pi, n)
    a, b = size[0], size[1]
    al, be = exponents[0], exponents[1]
    c, s = np.cos(th), np.sin(th)
    return np.stack([a * np.sign(c) * np.abs(c) ** (1 / al), b * np.sign(s) * np.abs(s) ** (1 / be)], -1)


def _snapshots(t: np.ndarray) -> np.ndarray:
    """Indices of the ticks nearest to every _SNAPSHOT_EVERY_S seconds, ends included."""
    times = np.arange(t[0], t[-1] + 1e-9, _SNAPSHOT_EVERY_S)
    idx = np.unique(np.clip(np.searchsorted(t, times), 0, len(t) - 1))
    return np.unique(np.append(idx, len(t) - 1))


def _nodes(record: RunRecord) -> np.ndarray:
    """(T, 5, 3) formation nodes, m: the four hand points and the payload node."""
    return np.concatenate([record.hand, record.payload[:, None]], axis=1)


def _fig_trajectory_3d(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = _figure(figsize=(8, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for k in range(len(record.obstacle_names)):
        verts, faces = superquadric_mesh(record.obstacle_size[k], record.obstacle_exponents[k], 16, 32)
        c0 = record.obstacle_center[0, k] if len(record.obstacle_center) else np.zeros(3)
        poly = Poly3DCollection((verts + c0)[faces], facecolor="#8a96a3", edgecolor="none", alpha=0.35)
        ax.add_collection3d(poly)
        if len(record.obstacle_center) and np.ptp(record.obstacle_center[:, k], axis=0).max() > 1e-6:
            ax.plot(*record.obstacle_center[:, k].T, color="#8a5a9b", lw=1, ls=":")
    for i in range(names.N_VEHICLES):
        ax.plot(*record.hand[:, i].T, color=_VEHICLE_COLORS[i], lw=1.2, label=f"UUV {i + 1}")
    ax.plot(*record.payload.T, color=_PAYLOAD_COLOR, lw=2, label="payload")
    ax.plot(*record.waypoint.T, color="k", lw=0.8, ls="--", label="planned path")
    nodes = _nodes(record)
    for n in _snapshots(record.t):
        for a, b in record.edges.tolist():
            ax.plot(*np.stack([nodes[n, a], nodes[n, b]]).T, color="0.3", lw=0.6)
    ax.scatter(*np.array([sc.planner.start_m, sc.planner.goal_m]).T, c=["g", "m"], s=30, depthshade=False)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"{sc.name}: trajectories, formation every {_SNAPSHOT_EVERY_S:g} s")
    pts = np.vstack([nodes.reshape(-1, 3), [sc.planner.goal_m], [sc.planner.start_m]])
    if len(record.obstacle_center):
        pts = np.vstack([pts, record.obstacle_center[0]])
    lo, hi = pts.min(0) - 2, pts.max(0) + 2
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.legend(loc="upper left", fontsize=8)
    return fig


def _fig_trajectory_xy(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:
    fig = _figure(figsize=(7, 7), layout="constrained")
    ax = fig.add_subplot()
    for k, name in enumerate(record.obstacle_names):
        sec = _section(record.obstacle_size[k], record.obstacle_exponents[k])
        c0 = record.obstacle_center[0, k] if len(record.obstacle_center) else np.zeros(3)
        ax.fill(sec[:, 0] + c0[0], sec[:, 1] + c0[1], color="#8a96a3", alpha=0.5, lw=0)
        ax.annotate(name, c0[:2], ha="center", va="center", fontsize=7)
        if len(record.obstacle_center) and np.ptp(record.obstacle_center[:, k], axis=0).max() > 1e-6:
            ax.plot(*record.obstacle_center[:, k, :2].T, color="#8a5a9b", lw=1, ls=":")
    for i in range(names.N_VEHICLES):
        ax.plot(*record.hand[:, i, :2].T, color=_VEHICLE_COLORS[i], lw=1.2, label=f"UUV {i + 1}")
    ax.plot(*record.payload[:, :2].T, color=_PAYLOAD_COLOR, lw=2, label="payload")
    ax.plot(*record.waypoint[:, :2].T, color="k", lw=0.8, ls="--", label="planned path")
    nodes = _nodes(record)
    for n in _snapshots(record.t):
        for a, b in record.edges.tolist():
            ax.plot(*np.stack([nodes[n, a, :2], nodes[n, b, :2]]).T, color="0.3", lw=0.6)
    ax.plot(*sc.planner.start_m[:2], "go", label="start")
    ax.plot(*sc.planner.goal_m[:2], "mo", label="goal")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{sc.name}: seen from above (obstacles cut through their centres)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _settled_window(record: RunRecord) -> float | None:
    """When the formation settled, s: the summary's settling time, else None."""
    ts = record.summary.get("settling_time_s")
    return float(ts) if ts is not None else None


def _fig_edge_errors(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:
    """Two panels sharing t: every e_ij(t) at full range, then the same zoomed to the settled errors.

    The lower panel's range is ±max(2.5 tolerance, 1.15 × the largest |e| after settling outside
    the reconfiguration windows), so the ±tolerance band is readable however large the transient.
    """
    fig = _figure(figsize=(8, 6.5), layout="constrained")
    axs = fig.subplots(2, 1, sharex=True, height_ratios=[1, 1.3])
    n = len(record.error)
    t = record.t[:n]
    lab = [str(i + 1) for i in range(names.N_VEHICLES)] + ["P"]
    tol = sc.formation.tolerance_m
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    for ax in axs:
        for j, (a, b) in enumerate(record.edges.tolist()):
            ax.plot(t, record.error[:, j], lw=1, color=cmap(j % 10), label=f"$e_{{{lab[a]}{lab[b]}}}$")
        ax.axhspan(-tol, tol, color="g", alpha=0.12, label=f"±{tol:g} m tolerance", gid="tolerance")
        ax.grid(alpha=0.3)
        ax.set_ylabel("edge error (m)")
    _mark_time(axs, marks)
    ts = _settled_window(record)
    counted = np.ones(n, bool)
    for a, b in marks.reconfig:
        counted &= ~((t >= a) & (t < b))
    if ts is not None:
        counted &= t >= ts
        axs[1].axvline(ts, color="k", lw=0.8, ls=":", gid="settled")
        axs[1].annotate(
            f"settled {ts:.1f} s",
            (ts, 0.02),
            xycoords=("data", "axes fraction"),
            xytext=(3, 0),
            textcoords="offset points",
            fontsize=7,
        )
    settled = np.abs(record.error[counted]).max() if counted.any() and record.error.size else 0.0
    lim = max(2.5 * tol, 1.15 * float(settled))
    axs[1].set_ylim(-lim, lim)
    axs[0].set_title("formation edge errors $e_{ij} = \\|p_i - p_j\\| - d_{ij}$")
    axs[1].set_title("zoomed to the settled errors (dotted: settling time)", fontsize=9)
    axs[0].legend(ncol=6, fontsize=7)
    axs[-1].set_xlabel("t (s)")
    return fig


def _fig_control_inputs(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    t = record.t[: len(record.tau_bar)]
    limits = sc.vehicle.limits
    for c, (ax, (axis, unit)) in enumerate(zip(axs, _AXES, strict=True)):
        for i in range(names.N_VEHICLES):
            ax.plot(t, record.tau_bar[:, i, c], color=_VEHICLE_COLORS[i], lw=1, label=f"UUV {i + 1}")
        for s in (-1, 1):
            ax.axhline(s * limits[c], color="0.5", lw=0.8, ls=":")
        ax.set_ylabel(f"τ̄ {axis} ({unit})")
        ax.grid(alpha=0.3)
    _mark_time(axs, marks)
    axs[0].legend(ncol=6, fontsize=7)
    axs[0].set_title("control inputs τ̄ (dotted: actuator limits)")
    axs[-1].set_xlabel("t (s)")
    return fig


def _fig_nn_weights(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    assert record.w_hat_norm is not None
    fig = _figure(figsize=(8, 4), layout="constrained")
    ax = fig.add_subplot()
    t = record.t[: len(record.w_hat_norm)]
    for i in range(names.N_VEHICLES):
        ax.plot(t, record.w_hat_norm[:, i], color=_VEHICLE_COLORS[i], lw=1, label=f"UUV {i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("‖Ŵ‖ (Frobenius)")
    ax.set_title("NN weight norms")
    ax.grid(alpha=0.3)
    _mark_time(ax, marks)
    ax.legend(fontsize=8)
    return fig


def _fig_phi_hat(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    assert record.phi_hat is not None
    fig = _figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    t = record.t[: len(record.phi_hat)]
    from matplotlib import colormaps

    cmap = colormaps["tab20"]  # 12 parameters: more than the default cycle's 10 colours
    for p in range(record.phi_hat.shape[2]):
        ax.plot(t, record.phi_hat[:, 0, p], lw=1, color=cmap(p % 20), label=f"$\\hat\\phi_{{{p + 1}}}$")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("ϕ̂ (UUV 1)")
    ax.set_title("adapted parameters of UUV 1")
    ax.grid(alpha=0.3)
    _mark_time(ax, marks)
    ax.legend(ncol=6, fontsize=7)
    return fig


def _fig_disturbance(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    est = record.disturbance_estimate
    assert est is not None
    true = record.disturbance_true
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    t = record.t[: len(est)]
    for c, ax in enumerate(axs):
        for i in range(names.N_VEHICLES):
            col = _VEHICLE_COLORS[i]
            ax.plot(t, est[:, i, c], color=col, lw=1, label=f"UUV {i + 1} estimate")
            if true is not None:
                ax.plot(
                    t[: len(true)],
                    true[: len(t), i, c],
                    color=col,
                    lw=0.8,
                    ls="--",
                    label=f"UUV {i + 1} true",
                )
        ax.set_ylabel(f"{'xyz'[c]} (N)")
        ax.grid(alpha=0.3)
    _mark_time(axs, marks)
    axs[0].set_title(
        "disturbance at the hand points: estimate (solid)" + (" vs true (dashed)" if true is not None else "")
    )
    axs[0].legend(ncol=4, fontsize=6)
    axs[-1].set_xlabel("t (s)")
    return fig


def _intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a (T,) mask as (first, last) index pairs."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def _peak_tension(record: RunRecord) -> tuple[np.ndarray, str]:
    """(T, 4) N: the per-tick peak tension when the log carries it (`peak_tension`), else the sampled one."""
    peak = getattr(record, "peak_tension", None)
    if peak is not None and len(peak) == len(record.tension):
        return np.asarray(peak, float), "peak per tick (every physics step)"
    return record.tension, "sampled at the log rate"


def _fig_tensions(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(names.N_VEHICLES, 1, sharex=True, sharey=True)
    tension, what = _peak_tension(record)
    t = record.t[: len(tension)]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for i, ax in enumerate(axs):
        ax.plot(t, tension[:, i], color=_VEHICLE_COLORS[i], lw=1)
        # a slack interval covers the ticks logged slack, and half a log period either side
        for a, b in _intervals(~record.taut[:, i] & ~record.broken[:, i]):
            ax.axvspan(t[a] - dt / 2, t[b] + dt / 2, color="0.6", alpha=0.35, lw=0, gid="slack")
        broke = np.flatnonzero(record.broken[:, i])
        if len(broke):
            ax.axvline(t[broke[0]], color="r", lw=1.2)
            ax.annotate(
                "broken", (t[broke[0]], 0), color="r", fontsize=7, xytext=(3, 3), textcoords="offset points"
            )
        ax.set_ylabel(f"cable {i + 1} (N)")
        ax.grid(alpha=0.3)
    _mark_time(axs, marks)
    if marks.reconfig or marks.events:
        axs[0].legend(fontsize=7, loc="upper right")
    axs[0].set_title(
        f"cable tensions, {what} (grey: slack; breaking strength {sc.cable.breaking_strength_n:g} N)",
        fontsize=9,
    )
    axs[-1].set_xlabel("t (s)")
    return fig


def _truth_at(record: RunRecord, t: np.ndarray) -> np.ndarray:
    """Indices of the state messages logged at times t (the navigation's are at the same log ticks)."""
    idx = np.searchsorted(record.t, t - 1e-9)
    return np.clip(idx, 0, len(record.t) - 1)


def _fig_navigation(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    n = record.sensing
    assert n is not None
    i = _truth_at(record, n.t)
    fig = _figure(figsize=(11, 5), layout="constrained")
    ax_xy, ax_z = fig.subplots(1, 2, width_ratios=(1, 1.4))
    for v in range(names.N_VEHICLES):
        c = _VEHICLE_COLORS[v]
        ax_xy.plot(record.body[i, v, 0], record.body[i, v, 1], color=c, lw=1.2, label=f"UUV {v + 1} truth")
        ax_xy.plot(n.body[:, v, 0], n.body[:, v, 1], color=c, lw=0.9, ls="--", label=f"UUV {v + 1} estimate")
        ax_z.plot(n.t, record.body[i, v, 2], color=c, lw=1.2)
        ax_z.plot(n.t, n.body[:, v, 2], color=c, lw=0.9, ls="--")
    pc = _PAYLOAD_COLOR
    ax_xy.plot(record.payload[i, 0], record.payload[i, 1], color=pc, lw=1.2, label="payload truth")
    ax_xy.plot(n.payload[:, 0], n.payload[:, 1], color=_PAYLOAD_COLOR, lw=0.9, ls="--", label="payload track")
    ax_z.plot(n.t, record.payload[i, 2], color=_PAYLOAD_COLOR, lw=1.2)
    ax_z.plot(n.t, n.payload[:, 2], color=_PAYLOAD_COLOR, lw=0.9, ls="--")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x (m)")
    ax_xy.set_ylabel("y (m)")
    ax_xy.grid(alpha=0.3)
    ax_xy.legend(fontsize=6, ncol=2)
    ax_xy.set_title("estimate (dashed) against truth (solid), from above")
    ax_z.set_xlabel("t (s)")
    ax_z.set_ylabel("z (m)")
    ax_z.grid(alpha=0.3)
    ax_z.set_title("height")
    _mark_time(ax_z, marks)
    return fig


def _fig_navigation_error(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    n = record.sensing
    assert n is not None
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    for v in range(names.N_VEHICLES):
        c = _VEHICLE_COLORS[v]
        axs[0].plot(n.t, n.position_error[:, v], color=c, lw=1, label=f"UUV {v + 1}")
        axs[0].plot(n.t, n.position_std[:, v], color=c, lw=0.8, ls=":")
        axs[1].plot(n.t, np.degrees(np.abs(n.heading_error[:, v])), color=c, lw=1)
        axs[1].plot(n.t, np.degrees(n.heading_std[:, v]), color=c, lw=0.8, ls=":")
    axs[2].plot(n.t, n.payload_error, color=_PAYLOAD_COLOR, lw=1, label="payload track")
    axs[2].plot(n.t, n.payload_std, color=_PAYLOAD_COLOR, lw=0.8, ls=":", label="its 1σ")
    axs[0].set_ylabel("|p̂ − p| (m)")
    axs[1].set_ylabel("|φ̂ − φ| (deg)")
    axs[2].set_ylabel("payload (m)")
    for ax in axs:
        ax.grid(alpha=0.3)
    _mark_time(axs, marks)
    axs[0].legend(ncol=4, fontsize=7)
    axs[2].legend(fontsize=7)
    axs[0].set_title("navigation error against the truth (dotted: the filter's own 1σ)")
    axs[-1].set_xlabel("t (s)")
    return fig


def _fig_link_age(record: RunRecord, sc: Scenario, marks: TimeMarks) -> Any:  # noqa: ARG001
    n = record.sensing
    assert n is not None
    fig = _figure(figsize=(8, 6), layout="constrained")
    axs = fig.subplots(2, 1, sharex=True)
    k = names.N_VEHICLES
    for v in range(k):  # sender v: its age as each other vehicle knows it, averaged over them
        others = [r for r in range(k) if r != v]
        axs[0].plot(n.link_t, n.link_age[:, others, v].mean(axis=1), color=_VEHICLE_COLORS[v], lw=1,
                    label=f"UUV {v + 1}")  # fmt: skip
    axs[0].plot(n.link_t, n.link_age[:, :, k].mean(axis=1), color=_PAYLOAD_COLOR, lw=1, label="payload")
    axs[0].set_ylabel("age (s)")
    axs[0].set_title("age of the news of each node, mean over the vehicles that receive it")
    axs[0].legend(ncol=5, fontsize=7)
    sent = np.maximum(n.delivered + n.lost, 1)
    axs[1].plot(n.link_t, n.lost, color="0.2", lw=1, label="lost")
    axs[1].plot(n.link_t, n.delivered, color="0.6", lw=1, label="delivered")
    axs[1].set_ylabel("packet-receiver pairs")
    axs[1].set_title(f"packets so far ({100.0 * n.lost[-1] / sent[-1]:.1f} % lost)")
    axs[1].legend(fontsize=7)
    for ax in axs:
        ax.grid(alpha=0.3)
    _mark_time(axs, marks)
    axs[-1].set_xlabel("t (s)")
    return fig


_MAKERS: dict[str, Callable[[RunRecord, Scenario, TimeMarks], Any]] = {
    "trajectory_3d": _fig_trajectory_3d,
    "trajectory_xy": _fig_trajectory_xy,
    "edge_errors": _fig_edge_errors,
    "control_inputs": _fig_control_inputs,
    "nn_weights": _fig_nn_weights,
    "phi_hat": _fig_phi_hat,
    "disturbance": _fig_disturbance,
    "tensions": _fig_tensions,
    "navigation": _fig_navigation,
    "navigation_error": _fig_navigation_error,
    "link_age": _fig_link_age,
}


def _scenario(record: RunRecord, source: str | Path) -> Scenario:
    return read_scenario(record, source)


def make_figure(record: RunRecord, stem: str, sc: Scenario | None = None) -> Any:
    """The matplotlib Figure of FIGURES[stem] for a read log (not saved: for tests and notebooks).

    Raises:
        KeyError: for a stem not in FIGURES. ValueError: if the log lacks the figure's data or its
            scenario record.
    """
    why = available_figures(record)[stem]
    if why is not None:
        raise ValueError(f"{stem}: {why}")
    sc = sc if sc is not None else _scenario(record, "<log>")
    return _MAKERS[stem](record, sc, time_marks(record))


def plot(
    mcap_path: str | Path,
    out_dir: str | Path,
    verbose: bool = True,
    fmt: str = "png",
    only: list[str] | None = None,
    dpi: float = _DPI,
) -> list[Path]:
    """Write the paper-style figures of a run's log in `out_dir`, as PNG, SVG or PDF.

    The figures are those of FIGURES, named `<stem>.<fmt>`. A figure whose data the log lacks
    (‖Ŵ‖, ϕ̂ or the disturbance estimate of a law without them) is skipped, never faked; with
    `verbose` each skip is reported as one line on stderr (`available_figures` gives the reasons).
    Time plots shade the reconfiguration windows and mark the events (`time_marks`).

    Args:
        mcap_path: a run.mcap written by the sim loop.
        out_dir: folder for the files (created).
        verbose: report skipped figures on stderr.
        fmt: "png", "svg" or "pdf" (vector).
        only: the stems to write (default: all of FIGURES).
        dpi: resolution of PNG files, dots per inch.

    Returns:
        The files written, in FIGURES order.

    Raises:
        ValueError: if the log is unreadable or lacks its scenario record, or for an unknown format.
    """
    if fmt not in FORMATS:
        raise ValueError(f"expected a format in {list(FORMATS)}, got {fmt!r}")
    unknown = set(only or ()) - set(FIGURES)
    if unknown:
        raise ValueError(f"unknown figures {sorted(unknown)}; expected some of {list(FIGURES)}")
    record = read_run(mcap_path)
    sc = _scenario(record, mcap_path)
    marks = time_marks(record)
    written: list[Path] = []
    # the folder is a real one (not a link), and each figure is put in place whole (io.safe): a stop
    # keeps the figures already written
    with safe.OutFolder(out_dir, what="the figures") as folder:
        for stem, why in available_figures(record).items():
            if only is not None and stem not in only:
                continue
            if why is not None:
                if verbose and not (stem in SENSING_FIGURES and record.sensing is None):
                    print(f"plot: skipped {stem}.{fmt}: {why}", file=sys.stderr)
                continue
            fig = _MAKERS[stem](record, sc, marks)  # Agg, without pyplot: nothing to close
            with folder.atomic(f"{stem}.{fmt}") as f:
                fig.savefig(f, dpi=dpi, format=fmt)
            written.append(folder.path / f"{stem}.{fmt}")
    return written
