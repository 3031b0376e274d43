"""Observers of a `Simulation`: the MCAP run log, a progress bar, a per-tick callback.

Each watches ticks and never changes the simulation; `Simulation` calls `on_reset` with the first
tick, `on_tick` after every step and `on_close` once, however the run ended.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco

from uuvtransport import __version__
from uuvtransport.config.schema import scenario_to_toml
from uuvtransport.io.log import RunLog
from uuvtransport.sim.recorder import Recorder
from uuvtransport.sim.summary import SimResult, strict_json

if TYPE_CHECKING:
    from uuvtransport.sim.simulation import Simulation, Tick

__all__ = ["McapRecorder", "ProgressBar", "TickCallback", "write_summary"]


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write summary.json atomically (a reader never sees half a file) and as strict JSON."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(strict_json(summary), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)


class McapRecorder:
    """Writes DIR/run.mcap (the contract's topics at the log rate, events, metadata) and DIR/summary.json.

    The log is written to a hidden partial file and renamed when the run closes, so run.mcap is
    always a whole, readable file.

    Args:
        out_dir: the run's folder (created).
        command_line: recorded in the log's `run` metadata.
    """

    def __init__(self, out_dir: str | Path, command_line: str = "") -> None:
        self.out = Path(out_dir)
        self.command_line = command_line
        self.log: RunLog | None = None
        self.recorder: Recorder | None = None
        self.mcap_path: Path | None = None
        self.summary_path: Path | None = None

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        sc = sim.scenario
        self.out.mkdir(parents=True, exist_ok=True)
        self._tmp = self.out / ".run.mcap.partial"
        run_meta = {
            "package_version": __version__,
            "mujoco_version": mujoco.__version__,
            "seed": sim.seed,
            "timestep_s": sc.sim.timestep_s,
            "control_rate_hz": sc.sim.control_rate_hz,
            "log_rate_hz": sc.sim.log_rate_hz,
            "command_line": self.command_line,
            "scenario": sc.name,
            "scenario_file": sc.source,
            "controller": sim.controller_name,
            "duration_s": sc.duration_s,
        }
        assert sim.scene is not None
        self.log = RunLog(self._tmp, run_meta, scenario_to_toml(sc), Recorder.frames(sc))
        self.recorder = Recorder(self.log, sc, sim.scene, sim.measure)
        self.recorder.setup(0.0, sim.obstacle_state(0.0)[0])
        self.log.event(
            0.0, f"run started: scenario {sc.name}, seed {sim.seed}, controller {sim.controller_name}"
        )
        self.on_tick(sim, tick)

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        log, rec = self.log, self.recorder
        assert log is not None and rec is not None and sim.data is not None
        for e in tick.events:
            log.event(e.t, e.text, e.level)
        if tick.log:
            centers, vels = sim.obstacle_state(tick.t) if sim.scenario.obstacles else (None, None)
            rec.tick(
                tick.t,
                sim.data,
                tick.measurement,
                tick.reference,
                tick.command,
                tick.tension,
                sim.rest_length,
                sim.broken,
                sim.force,
                centers,
                vels,
            )

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        log = self.log
        if log is None:
            return
        s = result.summary
        summary = s.to_dict()
        level = "info" if s.status in ("reached_goal", "timeout") else "error"
        assert sim.data is not None
        log.event(float(sim.data.time), f"run ended: {s.status} ({s.reason})", level)
        log.close(summary)
        self.log = None
        self.mcap_path = self.out / "run.mcap"
        os.replace(self._tmp, self.mcap_path)
        self.summary_path = self.out / "summary.json"
        write_summary(self.summary_path, summary)


class ProgressBar:
    """A tqdm bar on stderr in simulated seconds (only on a terminal); it ends where the run ends."""

    def __init__(self, desc: str = "", force: bool = False) -> None:
        self.desc = desc
        self.enabled = force or sys.stderr.isatty()
        self.bar: Any = None

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        self.bar = tqdm(
            total=round(sim.scenario.duration_s),
            unit="sim s",
            desc=self.desc or sim.scenario.name,
            leave=False,
        )
        self._shown = 0

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        if self.bar is not None and int(tick.t) > self._shown:
            self.bar.update(int(tick.t) - self._shown)
            self._shown = int(tick.t)

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        if self.bar is not None:
            self.bar.total = max(self._shown, 1)  # the run's real end, not the scenario's full duration
            self.bar.refresh()
            self.bar.close()
            self.bar = None


class TickCallback:
    """Calls `fn(t, model, data)` after every physics tick (the older `run(on_tick=...)` hook)."""

    def __init__(self, fn: Callable[[float, mujoco.MjModel, mujoco.MjData], None]) -> None:
        self.fn = fn

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        self._t = tick.t

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        # only after physics that stepped (not for a run stopped between ticks) and did not diverge
        if tick.status != "diverged" and tick.t > self._t:
            self._t = tick.t
            self.fn(tick.t, sim.model, sim.data)

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        pass
