"""The scenario's tables, one module per table (or a few that belong together), each with its rules
beside it: `sim`, `water`, `bodies` ([vehicle], [payload]), `cable`, `guidance` ([formation],
[planner]), `controller`, `sensing`, `obstacles`, `events` ([disturbance], [[events]]) and `scenario`
(the whole, and `_validate`, which runs the rules in order)."""
