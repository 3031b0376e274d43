"""Facts about the fleet that the model files fix, defined once for every layer.

Plain constants (no imports), so that the controllers, the planner and the scene builder read the
same numbers; tests/test_physics.py checks the compiled model against them.
"""

from __future__ import annotations

__all__ = [
    "N_VEHICLES",
    "PAYLOAD_NODE",
    "DOUBLE_HOOK_HALF_SPACING_M",
    "HULL_HALF_LENGTH_M",
    "HULL_RADIUS_M",
    "VEHICLE_MASS_KG",
    "PAYLOAD_MASS_KG",
    "VEHICLE_INERTIA_KGM2",
    "PAYLOAD_INERTIA_KGM2",
    "PAYLOAD_HOOK_HEIGHT_M",
]

N_VEHICLES = 4  # vehicles 0..3; the formation's nodes are their hand points and then the payload node
PAYLOAD_NODE = N_VEHICLES  # the payload node's index among the formation's nodes
DOUBLE_HOOK_HALF_SPACING_M = 0.25  # payload_double.xml: hooks at ±0.25 m along the payload's x
HULL_HALF_LENGTH_M = 0.40  # uuv.xml: the hull ellipsoid's semi-axis along x, m
HULL_RADIUS_M = 0.08  # uuv.xml: the hull ellipsoid's semi-axes across, m
VEHICLE_MASS_KG = 10.0  # uuv.xml: the hull's rigid-body mass, kg
PAYLOAD_MASS_KG = 30.0  # payload_*.xml: the payload's rigid-body mass, kg
VEHICLE_INERTIA_KGM2 = (0.032, 0.33, 0.33)  # uuv.xml: the hull's principal inertia (roll, pitch, yaw)
PAYLOAD_INERTIA_KGM2 = (0.78, 1.08, 1.56)  # payload_*.xml: the payload's principal inertia
PAYLOAD_HOOK_HEIGHT_M = 0.2  # payload_*.xml: the hooks' height above the payload's centre
