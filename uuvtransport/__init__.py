"""uuvtransport: four UUVs towing a buoyant payload on cables, in MuJoCo.

The public API, imported lazily so that `import uuvtransport.guidance.iff` (plain numpy) does not pull
in MuJoCo:

    from uuvtransport import load_scenario, run, read_run
    result = run(load_scenario("single_lift"), "runs/latest")
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "config.schema",
    "ScenarioError": "config.schema",
    "load_scenario": "config.schema",
    "parse_scenario": "config.schema",
    "run": "sim.loop",
    "RunResult": "sim.loop",
    "build_scene": "model.scene",
    "read_run": "io.log",
    "RunRecord": "io.log",
    "IFFPlanner": "guidance.iff",
    "PlanningError": "guidance.iff",
    "FormationGeometry": "guidance.formation",
    "FormationScaler": "guidance.formation",
    "Controller": "control.interface",
    "Measurement": "control.interface",
    "Reference": "control.interface",
    "Command": "control.interface",
    "BaselinePD": "control.interface",
    "AdaptiveNNController": "control.adaptive_nn",
    "PaperGains": "control.adaptive_nn",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
