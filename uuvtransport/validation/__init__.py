"""Validation: the physics checked against values from outside the simulated path.

`uuvtransport validate` (`command.main`) runs the cases (`cases`: added mass, buoyancy, statics,
drag trials, Kirchhoff's coast, Prestero's REMUS 100 in `remus`, snatch and pendulum; `cable_cases`:
the cables with mass) and, with `--crosscheck`, the cross-checks against MoorDyn and Capytaine
(`crosscheck`). The families share the set-ups in `setups` and the table's rows in `table`; the
room sits above the simulation and nothing below it imports it (docs/validation.md).
"""
