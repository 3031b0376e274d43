"""A published case for the coefficient method: the REMUS 100 hull as Prestero (2001) gives it.

T. Prestero, "Verification of a six-degree of freedom simulation model for the REMUS autonomous
underwater vehicle", MSc thesis, MIT/WHOI, 2001: the hull's Myring profile (his Table 2.1: nose length
a = 0.191 m with offset 0.0165 m, exponent n = 2, midbody b = 0.654 m, tail c = 0.541 m with offset
0.0368 m, tail half-angle θ = 0.436 rad, diameter d = 0.191 m; total length 1.3327 m, the origin at the
centre of buoyancy 0.611 m aft of the nose), the fins (planform S = 6.65e-3 m² each, span 0.0857 m, on
the tail between 0.611 and 0.685 m aft of the origin, crossflow drag coefficient 0.56) and the water
(ρ = 1030 kg/m³). His published coefficients (Appendix, as reproduced in the open REMUS models; his
sign convention, force = coefficient × state product) are what `uuvtransport validate` holds
`model.hydro.body_of_revolution` to. His C_dc = 1.1 (Hoerner's cylinder) and the trim speed 1.5 m/s
set the strip theory's and the skin friction's inputs; ν = 1.19e-6 m²/s is sea water at 15 °C (ITTC).

The values are typed in from the publication: nothing here is computed by the project's code.
"""

from __future__ import annotations

import math

import numpy as np

from uuvtransport.model.hydro import Fin, Profile

__all__ = ["profile", "FINS", "DENSITY", "VISCOSITY", "SPEED", "CROSSFLOW_CD", "PUBLISHED"]

DENSITY = 1030.0  # kg/m³ (Prestero)
VISCOSITY = DENSITY * 1.19e-6  # Pa·s: sea water at 15 °C
SPEED = 1.5  # m/s, his trim speed
CROSSFLOW_CD = 1.1  # his hull crossflow drag coefficient (Hoerner)
FINS = Fin(x_front_m=-0.611, x_back_m=-0.685, span_m=0.0857, crossflow_cd=0.56)

# (name, published value, unit, which entry of Hydrodynamics it is, band, why the band)
PUBLISHED = (
    ("X_u|u| axial drag", -1.62, "kg/m", ("quadratic_drag", 0), 0.10,
     "his PNA form of Hoerner's formula against ours on the wetted area"),
    ("Y_v|v| crossflow drag", -131.0, "kg/m", ("quadratic_drag", 1), 0.10, "the same strip theory"),
    ("N_r|r| yaw damping", -9.40, "kg·m²", ("quadratic_drag", 5), 0.15,
     "the same strip theory; the fins' share (~10 %) is lumped at their mid-chord"),
    ("X_u̇ axial added mass", -0.93, "kg", ("added_mass", 0), 0.10, "both Lamb's k₁ of the spheroid"),
    ("Y_v̇ sway added mass", -35.5, "kg", ("added_mass", 1), 0.15,
     "his strip theory has no 3-D end correction, ours Lamb's (−7 % at l/d = 7)"),
    ("M_q̇ pitch added inertia", -4.88, "kg·m²", ("added_mass", 4), 0.15,
     "his strip theory has no 3-D end correction, ours Lamb's (−13 % at l/d = 7)"),
)  # fmt: skip


def profile(n: int = 1200) -> Profile:
    """The Myring hull (Prestero Table 2.1) as R(x), x from the tail to the nose about the centre of
    buoyancy, m."""
    a, a_off, b, c, c_off, d, nose_n, theta = 0.191, 0.0165, 0.654, 0.541, 0.0368, 0.191, 2.0, 0.436
    length = a - a_off + b + c - c_off
    s_nose = (a - a_off) * (1.0 - np.cos(np.linspace(0.0, math.pi / 2, n)))
    s_mid = np.linspace(a - a_off, a - a_off + b, n // 3)[1:]
    s_tail = np.linspace(a - a_off + b, length, n)[1:]
    s = np.concatenate([s_nose, s_mid, s_tail])  # distance aft of the nose
    r = np.empty_like(s)
    nose = s < a - a_off
    r[nose] = 0.5 * d * (1.0 - ((s[nose] + a_off - a) / a) ** 2) ** (1.0 / nose_n)
    mid = (~nose) & (s <= a - a_off + b)
    r[mid] = 0.5 * d
    tail = s > a - a_off + b
    t = s[tail] - (a - a_off + b)
    tan = math.tan(theta)
    r[tail] = 0.5 * d - (3.0 * d / (2.0 * c * c) - tan / c) * t * t + (d / c**3 - tan / c**2) * t**3
    x = 0.611 - s  # nose positive, origin at the centre of buoyancy
    return Profile(x=x[::-1].copy(), r=np.maximum(r[::-1], 0.0))
