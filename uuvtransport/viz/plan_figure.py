"""A paper-style figure of a planned path among obstacles: a 3-D view and a top (xy) view side by side.

Moving obstacles are drawn at a few instants (fading in with time) and their centres' paths are
drawn and labelled, so which surface is where when reads from the figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from uuvtransport.guidance.iff import Obstacle, PlannedPath
from uuvtransport.io import safe

__all__ = ["draw_plan", "make_plan_figure"]

_SQUARE = [0, 1, 2, 3, 0]  # the vehicle square's outline, node indices


def _instants(path: PlannedPath, n: int) -> np.ndarray:
    """n times spread over the path, s."""
    return np.linspace(float(path.times[0]), float(path.times[-1]), n)


def draw_plan(
    path: PlannedPath,
    obstacles: list[Obstacle] | tuple[Obstacle, ...],
    out_png: str | Path,
    scales: np.ndarray | None = None,
    shapes: np.ndarray | None = None,
    title: str = "IFF planned path",
    formation_every_s: float = 5.0,
    moving_instants: int = 3,
    fmt: str | None = None,
) -> Path:
    """Draw the path (coloured by time), the obstacles' Γ = 1 surfaces and the formation.

    Args:
        path: the planned path (times (k,) s, points (k, 3) m).
        obstacles: the real obstacles; moving ones are drawn at `moving_instants` times, fading.
        out_png: where to write the figure (PNG unless `fmt` or the suffix says otherwise).
        scales: (k,) formation scale per path point (shown in the title range), or None.
        shapes: (k, 5, 3) desired nodes relative to the payload node, m, per path point; the square
            and the cables to the payload are drawn every `formation_every_s` seconds. None: no formation.
        title: the figure's title; the path's status, duration and scale range follow it on the same line.
        formation_every_s: spacing of the formation snapshots, s.
        moving_instants: how many instants a moving obstacle is drawn at (each labelled with its time).
        fmt: "png", "svg" or "pdf"; None: from the suffix of `out_png` (PNG if it has none).

    Returns:
        The path of the file written.
    """
    fig = make_plan_figure(path, obstacles, scales, shapes, title, formation_every_s, moving_instants)
    out = Path(out_png)
    with safe.atomic_file(out) as f:  # whole or not at all, never through a planted link
        fig.savefig(f, dpi=110, format=fmt or out.suffix.lstrip(".") or "png", bbox_inches="tight")
    return out


def make_plan_figure(
    path: PlannedPath,
    obstacles: list[Obstacle] | tuple[Obstacle, ...],
    scales: np.ndarray | None = None,
    shapes: np.ndarray | None = None,
    title: str = "IFF planned path",
    formation_every_s: float = 5.0,
    moving_instants: int = 3,
) -> Any:
    """The figure `draw_plan` saves, on the Agg canvas without pyplot's global state (no backend is
    chosen, nothing to close); arguments as there."""
    fig = Figure(figsize=(13, 6))
    FigureCanvasAgg(fig)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    pts, t = np.asarray(path.points), np.asarray(path.times)
    norm = Normalize(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)

    for ob in obstacles:
        times = [0.0] if ob.is_static else list(_instants(path, moving_instants))
        for j, ti in enumerate(times):
            alpha = 0.35 if ob.is_static else 0.15 + 0.35 * (j + 1) / len(times)
            x, y, z = ob.surface_mesh(ti, n=20)
            ax3.plot_surface(
                x, y, z, color="tab:gray" if ob.is_static else "tab:red", alpha=alpha, linewidth=0
            )
            # Top view: the footprint of the surface seen from above (the convex hull of its xy points).
            ax2.fill(*_footprint(x, y), color="tab:gray" if ob.is_static else "tab:red", alpha=alpha, lw=0)
        c = ob.position(0.0)
        if ob.is_static:
            ax2.annotate(ob.name, (c[0], c[1]), fontsize=7, ha="center", va="center")
        else:
            _mover_path(ax2, ax3, ob, path, times)

    seg = np.stack([pts[:-1], pts[1:]], axis=1)
    lc3 = Line3DCollection(seg, cmap="viridis", norm=norm, linewidths=2)
    lc3.set_array(t[:-1])
    ax3.add_collection3d(lc3)
    lc2 = LineCollection(list(seg[:, :, :2]), cmap="viridis", norm=norm, linewidths=2)
    lc2.set_array(t[:-1])
    ax2.add_collection(lc2)
    a, b = pts[0], pts[-1]
    ax3.scatter(a[0], a[1], a[2], color="tab:green", s=30, label="start")
    ax3.scatter(b[0], b[1], b[2], color="tab:blue", marker="*", s=80, label="end")
    ax2.scatter(a[0], a[1], color="tab:green", s=30, label="start")
    ax2.scatter(b[0], b[1], color="tab:blue", marker="*", s=80, label="end")

    if shapes is not None:
        shapes = np.asarray(shapes)
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
        every = max(1, int(round(formation_every_s / dt)))
        for k in range(0, len(pts), every):
            nodes = pts[k][None, :] + shapes[k]
            col = matplotlib.colormaps["viridis"](norm(t[k]))
            ax3.plot(*nodes[_SQUARE].T, color=col, lw=1)
            for i in range(4):
                ax3.plot(*np.stack([nodes[i], nodes[4]]).T, color=col, lw=0.6, ls=":")
            ax2.plot(nodes[_SQUARE, 0], nodes[_SQUARE, 1], color=col, lw=1)
            ax2.plot(nodes[4, 0], nodes[4, 1], "o", color=col, ms=2)

    lo = pts.min(axis=0) - 3.0
    hi = pts.max(axis=0) + 3.0
    for ob in obstacles:
        # every instant a surface is drawn at is inside the axes (moving ones included)
        for ti in [0.0] if ob.is_static else list(_instants(path, moving_instants)):
            c, s = ob.position(float(ti)), np.asarray(ob.size)
            lo, hi = np.minimum(lo, c - s), np.maximum(hi, c + s)
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect(tuple(np.maximum(hi - lo, 1e-6)))
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax2.set_xlim(lo[0], hi[0])
    ax2.set_ylim(lo[1], hi[1])
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("y (m)")
    ax2.legend(loc="upper left", fontsize=8)
    fig.colorbar(lc2, ax=ax2, label="time (s)")
    line = f"{title}: {path.status} ({path.reason}), {float(t[-1] - t[0]):.0f} s"
    if scales is not None and len(scales):
        line += f", formation scale {float(np.min(scales)):.2f}-{float(np.max(scales)):.2f}"
    fig.suptitle(line, fontsize=10)
    fig.tight_layout()
    return fig


def _mover_path(ax2: Any, ax3: Any, ob: Obstacle, path: PlannedPath, instants: list[float]) -> None:
    """A moving obstacle's centre path over the plan (dotted, arrowed) and its name and times."""
    ts = np.linspace(float(path.times[0]), float(path.times[-1]), 120)
    c = np.array([ob.position(float(ti)) for ti in ts])
    ax2.plot(c[:, 0], c[:, 1], color="tab:red", lw=1, ls=":", gid=f"mover:{ob.name}")
    ax3.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:red", lw=1, ls=":")
    if np.ptp(c[:, :2], axis=0).max() > 1e-6:
        k = max(1, len(c) - 6)
        ax2.annotate(
            "", c[-1, :2], c[k - 1, :2], arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1}
        )
    c0 = ob.position(float(instants[0]))
    ax2.annotate(
        f"{ob.name} (moving)",
        (c0[0], c0[1]),
        fontsize=7,
        ha="center",
        va="bottom",
        xytext=(0, 6),
        textcoords="offset points",
        color="darkred",
    )
    for ti in instants:
        p = ob.position(float(ti))
        ax2.plot(p[0], p[1], "o", color="darkred", ms=2.5)
        ax2.annotate(
            f"{ti:.0f} s",
            (p[0], p[1]),
            fontsize=6,
            xytext=(3, -8),
            textcoords="offset points",
            color="darkred",
        )


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _footprint(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (convex-hull) outline of a surface mesh seen from above, for filling."""
    p = np.unique(np.round(np.stack([x.ravel(), y.ravel()], axis=1), 9), axis=0)
    if len(p) < 3:
        return p[:, 0], p[:, 1]
    # Andrew's monotone chain.
    p = p[np.lexsort((p[:, 1], p[:, 0]))]

    def half(points: np.ndarray) -> list[np.ndarray]:
        h: list[np.ndarray] = []
        for q in points:
            while len(h) >= 2 and _cross(h[-1] - h[-2], q - h[-2]) <= 0:
                h.pop()
            h.append(q)
        return h

    hull = np.array(half(p)[:-1] + half(p[::-1])[:-1])
    return hull[:, 0], hull[:, 1]
