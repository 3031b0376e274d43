"""uuvtransport: four UUVs towing a buoyant payload on cables, in MuJoCo.

The public API, imported lazily so that `import uuvtransport.planner` (plain numpy) does not pull
in MuJoCo:

    from uuvtransport import load_scenario, run, read_run
    result = run(load_scenario("single_lift"), "runs/latest")
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "config",
    "ScenarioError": "config",
    "load_scenario": "config",
    "parse_scenario": "config",
    "run": "sim",
    "RunResult": "sim",
    "build_scene": "scene",
    "read_run": "log",
    "RunRecord": "log",
    "IFFPlanner": "planner",
    "PlanningError": "planner",
    "FormationGeometry": "formation",
    "FormationScaler": "formation",
    "Controller": "controllers",
    "Measurement": "controllers",
    "Reference": "controllers",
    "Command": "controllers",
    "BaselinePD": "controllers",
    "AdaptiveNNController": "adaptive_nn",
    "PaperGains": "adaptive_nn",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
