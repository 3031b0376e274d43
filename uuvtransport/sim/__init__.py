"""The simulation: Simulation (reset/step/run), building the parts, faults, live metrics."""
