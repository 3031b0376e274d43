"""Guidance: the IFF planner, the formation geometry and scaler, per control tick."""
