"""Paper-style figures (PNG) of a run's log: trajectories, edge errors, inputs, adaptation, tensions."""

from __future__ import annotations

import sys
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from uuvtransport.config.schema import Scenario, parse_scenario
from uuvtransport.io.log import RunRecord, read_run
from uuvtransport.model import names
from uuvtransport.model.scene import superquadric_mesh

__all__ = ["FIGURES", "available_figures", "plot"]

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
}
_DPI = 150
_SNAPSHOT_EVERY_S = 5.0  # formation snapshots on the trajectory figures
_VEHICLE_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd"]
_PAYLOAD_COLOR = "#d62728"
_AXES = (("surge", "N"), ("pitch", "N·m"), ("yaw", "N·m"))


def available_figures(record: RunRecord) -> dict[str, str | None]:
    """For each figure of FIGURES: None if the log has its data, else why it is skipped."""
    no_ctrl = "the log has no /uuvtransport/control messages"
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


def _fig_trajectory_3d(record: RunRecord, sc: Scenario, out: Path) -> None:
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
    fig.savefig(out, dpi=_DPI)


def _fig_trajectory_xy(record: RunRecord, sc: Scenario, out: Path) -> None:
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
    fig.savefig(out, dpi=_DPI)


def _fig_edge_errors(record: RunRecord, sc: Scenario, out: Path) -> None:
    fig = _figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    t = record.t[: len(record.error)]
    lab = [str(i + 1) for i in range(names.N_VEHICLES)] + ["P"]
    for j, (a, b) in enumerate(record.edges.tolist()):
        ax.plot(t, record.error[:, j], lw=1, label=f"$e_{{{lab[a]}{lab[b]}}}$")
    tol = sc.formation.tolerance_m
    ax.axhspan(-tol, tol, color="g", alpha=0.1, label=f"±{tol:g} m tolerance")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("edge error (m)")
    ax.set_title("formation edge errors $e_{ij} = \\|p_i - p_j\\| - d_{ij}$")
    ax.grid(alpha=0.3)
    ax.legend(ncol=5, fontsize=7)
    fig.savefig(out, dpi=_DPI)


def _fig_control_inputs(record: RunRecord, sc: Scenario, out: Path) -> None:
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(3, 1, sharex=True)
    t = record.t[: len(record.tau_bar)]
    limits = (sc.vehicle.max_surge_n, sc.vehicle.max_pitch_nm, sc.vehicle.max_yaw_nm)
    for c, (ax, (axis, unit)) in enumerate(zip(axs, _AXES, strict=True)):
        for i in range(names.N_VEHICLES):
            ax.plot(t, record.tau_bar[:, i, c], color=_VEHICLE_COLORS[i], lw=1, label=f"UUV {i + 1}")
        for s in (-1, 1):
            ax.axhline(s * limits[c], color="0.5", lw=0.8, ls=":")
        ax.set_ylabel(f"τ̄ {axis} ({unit})")
        ax.grid(alpha=0.3)
    axs[0].legend(ncol=4, fontsize=7)
    axs[0].set_title("control inputs τ̄ (dotted: actuator limits)")
    axs[-1].set_xlabel("t (s)")
    fig.savefig(out, dpi=_DPI)


def _fig_nn_weights(record: RunRecord, sc: Scenario, out: Path) -> None:  # noqa: ARG001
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
    ax.legend(fontsize=8)
    fig.savefig(out, dpi=_DPI)


def _fig_phi_hat(record: RunRecord, sc: Scenario, out: Path) -> None:  # noqa: ARG001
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
    ax.legend(ncol=6, fontsize=7)
    fig.savefig(out, dpi=_DPI)


def _fig_disturbance(record: RunRecord, sc: Scenario, out: Path) -> None:  # noqa: ARG001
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
    axs[0].set_title(
        "disturbance at the hand points: estimate (solid)" + (" vs true (dashed)" if true is not None else "")
    )
    axs[0].legend(ncol=4, fontsize=6)
    axs[-1].set_xlabel("t (s)")
    fig.savefig(out, dpi=_DPI)


def _intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs of True in a (T,) mask as (first, last) index pairs."""
    d = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def _fig_tensions(record: RunRecord, sc: Scenario, out: Path) -> None:
    fig = _figure(figsize=(8, 7), layout="constrained")
    axs = fig.subplots(names.N_VEHICLES, 1, sharex=True, sharey=True)
    t = record.t[: len(record.tension)]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    for i, ax in enumerate(axs):
        ax.plot(t, record.tension[:, i], color=_VEHICLE_COLORS[i], lw=1)
        # a slack interval covers the ticks logged slack, and half a log period either side
        for a, b in _intervals(~record.taut[:, i] & ~record.broken[:, i]):
            ax.axvspan(t[a] - dt / 2, t[b] + dt / 2, color="0.6", alpha=0.35, lw=0)
        broke = np.flatnonzero(record.broken[:, i])
        if len(broke):
            ax.axvline(t[broke[0]], color="r", lw=1.2)
            ax.annotate(
                "broken", (t[broke[0]], 0), color="r", fontsize=7, xytext=(3, 3), textcoords="offset points"
            )
        ax.set_ylabel(f"cable {i + 1} (N)")
        ax.grid(alpha=0.3)
    axs[0].set_title(f"cable tensions (grey: slack; breaking strength {sc.cable.breaking_strength_n:g} N)")
    axs[-1].set_xlabel("t (s)")
    fig.savefig(out, dpi=_DPI)


_MAKERS: dict[str, Callable[[RunRecord, Scenario, Path], None]] = {
    "trajectory_3d": _fig_trajectory_3d,
    "trajectory_xy": _fig_trajectory_xy,
    "edge_errors": _fig_edge_errors,
    "control_inputs": _fig_control_inputs,
    "nn_weights": _fig_nn_weights,
    "phi_hat": _fig_phi_hat,
    "disturbance": _fig_disturbance,
    "tensions": _fig_tensions,
}


def plot(mcap_path: str | Path, out_dir: str | Path, verbose: bool = True) -> list[Path]:
    """Write the paper-style figures of a run's log as PNG files in `out_dir`.

    The figures are those of FIGURES, named `<stem>.png`. A figure whose data the log lacks
    (‖Ŵ‖, ϕ̂ or the disturbance estimate of a law without them) is skipped, never faked; with
    `verbose` each skip is reported as one line on stderr (`available_figures` gives the reasons).

    Args:
        mcap_path: a run.mcap written by the sim loop.
        out_dir: folder for the PNG files (created).
        verbose: report skipped figures on stderr.

    Returns:
        The PNG files written, in FIGURES order.

    Raises:
        ValueError: if the log is unreadable or lacks its scenario record.
    """
    record = read_run(mcap_path)
    toml = record.metadata.get("scenario", {}).get("toml")
    if not toml:
        raise ValueError(f"{mcap_path}: the log has no 'scenario' metadata record")
    sc = parse_scenario(tomllib.loads(toml), f"{mcap_path}#scenario")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for stem, why in available_figures(record).items():
        if why is not None:
            if verbose:
                print(f"plot: skipped {stem}.png: {why}", file=sys.stderr)
            continue
        path = out / f"{stem}.png"
        _MAKERS[stem](record, sc, path)
        written.append(path)
    return written
