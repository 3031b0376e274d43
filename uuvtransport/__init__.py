"""uuvtransport: four UUVs towing a buoyant payload on cables, in MuJoCo.

The public API, imported lazily so that `import uuvtransport.guidance.iff` (plain numpy) does not pull
in MuJoCo:

    from uuvtransport import Simulation, load_scenario, run
    sc = load_scenario("single_lift", overrides={"duration_s": 60.0})
    result = run(sc, "runs/latest")                    # run.mcap + summary.json
    sim = Simulation(sc); tick = sim.reset(seed=1)     # or step it yourself
    while not tick.done:
        tick = sim.step()
    sim.result().trace.edge_error                      # (n, 9) per-tick edge errors, m
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

# MuJoCo picks its OpenGL backend from MUJOCO_GL when `mujoco` is first imported (through any of the
# package's modules): off-screen EGL for the video writer and the renderer (viz/gl.py), unless chosen
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

_EXPORTS = {
    "Scenario": "config.schema",
    "ScenarioError": "config.schema",
    "load_scenario": "config.schema",
    "parse_scenario": "config.schema",
    "override": "config.schema",
    "Simulation": "sim.simulation",
    "Tick": "sim.simulation",
    "Observer": "sim.simulation",
    "Planner": "control.interface",
    "SimResult": "sim.summary",
    "Summary": "sim.summary",
    "Trace": "sim.summary",
    "McapRecorder": "sim.observers",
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

if TYPE_CHECKING:  # what a type checker sees; at run time the names load lazily (__getattr__)
    from uuvtransport.config.schema import Scenario, ScenarioError, load_scenario, override, parse_scenario
    from uuvtransport.control.adaptive_nn import AdaptiveNNController, PaperGains
    from uuvtransport.control.interface import (
        BaselinePD,
        Command,
        Controller,
        Measurement,
        Planner,
        Reference,
    )
    from uuvtransport.guidance.formation import FormationGeometry, FormationScaler
    from uuvtransport.guidance.iff import IFFPlanner, PlanningError
    from uuvtransport.io.log import RunRecord, read_run
    from uuvtransport.model.scene import build_scene
    from uuvtransport.sim.loop import RunResult, run
    from uuvtransport.sim.observers import McapRecorder
    from uuvtransport.sim.simulation import Observer, Simulation, Tick
    from uuvtransport.sim.summary import SimResult, Summary, Trace

__all__ = [  # the same names as _EXPORTS (tests/test_layering.py), a literal for type checkers
    "__version__",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "override",
    "Simulation",
    "Tick",
    "Observer",
    "Planner",
    "SimResult",
    "Summary",
    "Trace",
    "McapRecorder",
    "run",
    "RunResult",
    "build_scene",
    "read_run",
    "RunRecord",
    "IFFPlanner",
    "PlanningError",
    "FormationGeometry",
    "FormationScaler",
    "Controller",
    "Measurement",
    "Reference",
    "Command",
    "BaselinePD",
    "AdaptiveNNController",
    "PaperGains",
]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
