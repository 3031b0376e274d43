"""Batched rotation helpers for the sensing (SO(3) exponential and logarithm on `kernels.nav`, heading and
pitch of a rotation). Any leading shape: vectors (..., 3), rotation matrices (..., 3, 3).
"""

from __future__ import annotations

import numpy as np

from uuvtransport.kernels import nav

__all__ = ["exp_so3", "log_so3", "heading_pitch"]


def exp_so3(w: np.ndarray) -> np.ndarray:
    """Exp([w]×) (..., 3, 3): the rotation by |w| rad about w/|w| (Rodrigues), for w (..., 3) rad."""
    w = np.asarray(w, dtype=float)
    flat = np.ascontiguousarray(w.reshape(-1, 3))
    out = np.empty((flat.shape[0], 3, 3))
    nav.exp_so3(flat, out)
    return out.reshape(w.shape[:-1] + (3, 3))


def log_so3(r: np.ndarray) -> np.ndarray:
    """w (..., 3) rad with exp_so3(w) = r, for rotation matrices r (..., 3, 3) of angle below π."""
    r = np.asarray(r, dtype=float)
    flat = np.ascontiguousarray(r.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], 3))
    nav.log_so3(flat, out)
    return out.reshape(r.shape[:-2] + (3,))


def heading_pitch(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(φ, θ), each (...,) rad: the heading (from +x towards +y) and pitch (nose up) of the body x axis.

    The conventions of `control.interface` (method.md §1): e1 = R e_x = (cθ cφ, cθ sφ, sθ).
    """
    return np.arctan2(r[..., 1, 0], r[..., 0, 0]), np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
