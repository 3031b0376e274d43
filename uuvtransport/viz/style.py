"""The viewers' shared look: one tension colour ramp, the vehicle and payload colours, the tension scale.

Every viewer (the MP4 renderer, the live video writer, the Rerun replay and the figures) colours
cables and labels vehicles through this module, so a colour means the same thing everywhere.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uuvtransport.model import names

__all__ = [
    "VEHICLE_RGBA",
    "VEHICLE_HEX",
    "PAYLOAD_RGBA",
    "PAYLOAD_HEX",
    "SLACK_RGBA",
    "BROKEN_RGBA",
    "RECONFIG_HEX",
    "EVENT_HEX",
    "GHOST_RGBA",
    "TENSION_STOPS",
    "TENSION_RAMP",
    "tension_scale",
    "tension_colors",
    "tension_cmap",
]

# One colour per vehicle (RGBA 0-255), reused in every panel so a vehicle reads the same everywhere.
VEHICLE_RGBA = np.array(
    [[31, 119, 180, 255], [255, 127, 14, 255], [44, 160, 44, 255], [148, 103, 189, 255]], dtype=np.uint8
)
VEHICLE_HEX = ["#{:02x}{:02x}{:02x}".format(*c[:3]) for c in VEHICLE_RGBA.tolist()]
PAYLOAD_RGBA = np.array([217, 64, 51, 255], dtype=np.uint8)
PAYLOAD_HEX = "#d94033"
SLACK_RGBA = np.array([150, 150, 150, 255], dtype=np.uint8)
BROKEN_RGBA = np.array([230, 0, 0, 255], dtype=np.uint8)
RECONFIG_HEX = "#f2c14e"  # shading of the formation's reconfiguration windows on time plots
EVENT_HEX = "#b03060"  # vertical markers of scenario events on time plots
# the estimated formation (with sensing on) drawn beside the true one: a translucent cyan ghost
GHOST_RGBA = np.array([0, 200, 230, 150], dtype=np.uint8)

# The tension ramp, 0 N to the scale: a small perceptual ramp (blue, teal, yellow, red), RGB 0-255.
TENSION_STOPS = np.array([0.0, 0.35, 0.7, 1.0])
TENSION_RAMP = np.array([[40, 70, 200], [20, 170, 160], [240, 200, 30], [220, 40, 30]], dtype=float)


def tension_scale(sc: Any) -> float:
    """The tension at the top of the ramp, N: four times a cable's share of the payload's net weight.

    The same scale the run log's Foxglove scene uses (sim/recorder.py), so a colour reads the same
    in every viewer; at least 1 N. `sc` is a Scenario (only `sc.payload.net_weight_n` is read).
    """
    return max(4.0 * abs(float(sc.payload.net_weight_n)) / names.N_VEHICLES, 1.0)


def tension_colors(tension: np.ndarray, taut: np.ndarray, broken: np.ndarray, t_max: float) -> np.ndarray:
    """RGBA (..., 4) uint8 per cable: the ramp from 0 N to `t_max` N when taut; grey slack; red broken.

    Args:
        tension: (...,) N. taut, broken: (...,) bool. t_max: the ramp's top, N (clipped above).
    """
    x = np.clip(np.asarray(tension, float) / max(t_max, 1e-9), 0.0, 1.0)
    rgb = np.stack([np.interp(x, TENSION_STOPS, TENSION_RAMP[:, c]) for c in range(3)], axis=-1)
    out = np.concatenate([rgb, np.full((*x.shape, 1), 255.0)], axis=-1).astype(np.uint8)
    out[~np.asarray(taut, bool)] = SLACK_RGBA
    out[np.asarray(broken, bool)] = BROKEN_RGBA
    return out


def tension_cmap() -> Any:
    """The tension ramp as a matplotlib colormap on [0, 1] (for colour bars on figures)."""
    from matplotlib.colors import LinearSegmentedColormap

    return LinearSegmentedColormap.from_list(
        "uuv_tension", list(zip(TENSION_STOPS.tolist(), (TENSION_RAMP / 255.0).tolist(), strict=True))
    )
