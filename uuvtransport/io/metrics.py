"""Figures derived from logged arrays that both the sim (its summary) and the viewers (figures) need.

Plain numpy, below both sim/ and viz/ in the layering, so the two compute them the same way
from the same code. `reconfiguring` moved here from sim/metrics.py (which re-exports it).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RECONFIG_GRACE_S", "reconfiguring"]

RECONFIG_GRACE_S = 5.0  # s: after the scale stops changing, errors this long after still count as reshaping


def reconfiguring(t: np.ndarray, scale: np.ndarray, grace_s: float = RECONFIG_GRACE_S) -> np.ndarray:
    """(T,) bool: ticks where the desired scale is changing, or changed less than grace_s ago."""
    moving = np.zeros_like(scale, dtype=bool)
    moving[1:] = np.abs(np.diff(scale)) > 1e-9
    out = moving.copy()
    last = -math.inf
    for k in range(len(t)):
        if moving[k]:
            last = t[k]
        elif t[k] - last < grace_s:
            out[k] = True
    return out
