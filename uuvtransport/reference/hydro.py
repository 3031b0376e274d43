"""Potential-flow added mass of an ellipsoid (Lamb, Hydrodynamics §373; Newman, Marine Hydrodynamics §4.15).

MuJoCo's ellipsoid fluid model applies only the velocity-dependent (Munk, Coriolis) added-mass terms;
the −m_A·v̇ inertia is disabled in the engine (docs/mujoco-notes.md, "Added mass"). These are the six
diagonal terms that `uuvtransport.sim.physics` puts into the mass matrix when `water.added_mass`
is on. Plain numpy (no scipy): the shape integrals by Gauss-Legendre quadrature after a change of
variable that maps λ ∈ [0, ∞) onto a finite interval with a smooth integrand.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["shape_integrals", "added_mass"]

# λ = s²·(u/(1−u))², u ∈ [0, 1): the integrand ~ λ^(-5/2) becomes ~ (1−u)² at u → 1, so a few hundred
# Gauss-Legendre nodes give the integrals to ~1e-12 for axis ratios up to ~100. Computed on first use,
# not at import: leggauss(400) is a 400×400 eigenproblem (1.7 s of a run's start on a busy 2-core
# machine, issue 23), and only this oracle needs it.


@functools.cache
def _quadrature() -> tuple[np.ndarray, np.ndarray]:
    """(u, w): the 400 Gauss-Legendre nodes mapped to [0, 1] and their weights."""
    nodes, weights = np.polynomial.legendre.leggauss(400)
    return 0.5 * (nodes + 1.0), 0.5 * weights


def shape_integrals(semi_axes: np.ndarray) -> np.ndarray:
    """(α0, β0, γ0) = abc ∫0^∞ dλ / ((k² + λ) Δ(λ)) for k = a, b, c; Δ = √((a²+λ)(b²+λ)(c²+λ)).

    Args:
        semi_axes: (3,) a, b, c in m (> 0), along the body's x, y, z.

    Returns:
        (3,) dimensionless; they sum to 2 (a sphere: 2/3 each).
    """
    a, b, c = (float(v) for v in semi_axes)
    if min(a, b, c) <= 0.0:
        raise ValueError(f"semi-axes must be positive, got {semi_axes}")
    s = (a * b * c) ** (1.0 / 3.0)  # the length scale of the change of variable
    u, w = _quadrature()
    lam = (s * u / (1.0 - u)) ** 2
    dlam = 2.0 * s * s * u / (1.0 - u) ** 3
    sq = np.array([a * a, b * b, c * c])[:, None]
    delta = np.sqrt(np.prod(sq + lam[None, :], axis=0))
    return a * b * c * ((dlam / delta)[None, :] / (sq + lam[None, :])) @ w


def added_mass(semi_axes: np.ndarray, density: float) -> np.ndarray:
    """The diagonal added mass of a solid ellipsoid in an ideal fluid, about its centre and axes.

    m_x = ρV α0 / (2 − α0) (y, z alike); about x:
    (ρV/5) (b² − c²)² (γ0 − β0) / (2 (b² − c²) + (b² + c²)(β0 − γ0)) (y, z alike).

    Args:
        semi_axes: (3,) a, b, c in m along the body's x, y, z.
        density: fluid density, kg/m³.

    Returns:
        (6,) [x, y, z] in kg then [roll, pitch, yaw] in kg·m²; a sphere gives ρV/2 and 0.
    """
    ax = np.asarray(semi_axes, dtype=float).reshape(3)
    a0 = shape_integrals(ax)
    rv = float(density) * 4.0 / 3.0 * np.pi * float(np.prod(ax))
    out = np.zeros(6)
    out[:3] = rv * a0 / (2.0 - a0)
    sq = ax * ax
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3  # rotation about k moves the fluid in the (i, j) plane
        d = sq[i] - sq[j]
        if abs(d) <= 1e-12 * (sq[i] + sq[j]):
            continue  # a body of revolution about k: no added inertia (0/0 in the formula, limit 0)
        num = d * d * (a0[j] - a0[i])
        den = 2.0 * d + (sq[i] + sq[j]) * (a0[i] - a0[j])
        out[3 + k] = rv / 5.0 * num / den
    return out
