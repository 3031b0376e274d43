"""Observers of a `Simulation`: the MCAP run log, a progress bar, a per-tick callback.

Each watches ticks and never changes the simulation; `Simulation` calls `on_reset` with the first
tick, `on_tick` after every step and `on_close` once, however the run ended. They read the `Tick` (its
world state included) and the scenario, never MuJoCo's data (`TickCallback`, the older hook whose
contract is to hand MuJoCo's model and data to a function, is the one exception).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from uuvtransport import __version__
from uuvtransport.config.schema import controller_additions, scenario_to_toml
from uuvtransport.errors import OutputError, WriteFailed
from uuvtransport.io.log import WALL_CLOCK_FIELDS, RunLog
from uuvtransport.io.safe import AtomicFile, OutFolder
from uuvtransport.sensing.pipeline import wrap_angle
from uuvtransport.sim.recorder import Recorder
from uuvtransport.sim.summary import SimResult, strict_json
from uuvtransport.versions import versions

if TYPE_CHECKING:
    from uuvtransport.sim.simulation import Simulation, Tick

__all__ = ["McapRecorder", "OutputError", "ProgressBar", "TickCallback", "write_summary"]


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write summary.json atomically (a reader never sees half a file) and as strict JSON.

    Through `io.safe`: a new exclusive temporary beside it, fsynced and renamed over `path` (a symlink
    at `path` is replaced, its target untouched).
    """
    with OutFolder(path.parent, what="the run's files") as folder:
        _write_summary(folder, path.name, summary)


def _write_summary(folder: OutFolder, name: str, summary: dict[str, Any]) -> None:
    text = json.dumps(strict_json(summary), indent=2, allow_nan=False) + "\n"
    folder.write_text(name, text)


def log_sensing(log: RunLog, sim: Simulation, tick: Tick) -> None:
    """A logged tick's sensing: the estimate beside the truth (`/uuvtransport/navigation`, at the same log
    time as `/uuvtransport/state`'s truth) and, with links, each vehicle's news as received with its age
    (`/uuvtransport/links`)."""
    st, sensing = tick.sensing, sim.sensing
    assert st is not None and sensing is not None
    est, true, nav = st.estimate, tick.measurement, st.nav
    pos_err = np.sqrt(((est.body_pos - true.body_pos) ** 2).sum(axis=1))
    head_err = wrap_angle(est.phi - true.phi)
    log.navigation(
        tick.t, hand=est.hand_pos, body=est.body_pos, payload=est.payload_pos,
        payload_velocity=est.payload_vel, hand_velocity=est.hand_vel, pitch=est.theta, heading=est.phi,
        roll=est.roll if est.roll is not None else np.zeros(len(est.phi)), position_std=nav.position_std,
        heading_std=nav.heading_std, payload_std=float(nav.payload_std), position_error=pos_err,
        heading_error=head_err, payload_error=float(np.linalg.norm(est.payload_pos - true.payload_pos)),
        cable_tension=est.cable_tension, thrust=sensing.applied, energy_wh=sensing.energy_wh,
    )  # fmt: skip
    if st.views is not None:
        stats = sensing.link_stats
        assert stats is not None
        hand = np.stack([np.vstack([v.hand_pos, v.payload_pos[None]]) for v in st.views])
        log.links(tick.t, hand=hand, age=st.age, sent=stats.sent, delivered=stats.delivered, lost=stats.lost)


class McapRecorder:
    """Writes DIR/run.mcap (the contract's topics at the log rate, events, metadata) and DIR/summary.json.

    The folder is locked for the run (a second run into it is refused), the log is written to a new
    hidden temporary and renamed when the run closes, so run.mcap is always a whole, readable file,
    and run.mcap and summary.json always come from the same run. Every file goes through `io.safe`:
    DIR itself must be a real folder (not a symbolic link), and nothing in it is written through a
    link. The log's `summary` record leaves out the wall-clock figures (`io.log.WALL_CLOCK_FIELDS`,
    kept in summary.json), so the same scenario, seed and command line give the same bytes.

    Args:
        out_dir: the run's folder (created).
        command_line: recorded in the log's `run` metadata.
        live: an `io.live.LiveServer` that gets every message the log gets (a live view), or None.
        root: a folder above `out_dir` whose every folder down to `out_dir` must be real (a sweep's
            DIR for DIR/runs/RUN_ID); default: `out_dir` alone.

    Raises:
        OutputError: the folder is a file, a symbolic link, or lies below a file, or another run holds it.
    """

    def __init__(
        self, out_dir: str | Path, command_line: str = "", live: Any = None, root: str | Path | None = None
    ) -> None:
        self.out = Path(out_dir)
        self.command_line = command_line
        self.live = live
        self.log: RunLog | None = None
        self.recorder: Recorder | None = None
        self.mcap_path: Path | None = None
        self.summary_path: Path | None = None
        self.error: str | None = None
        self._lock_fd = -1
        self._file: AtomicFile | None = None
        if str(out_dir) == "":
            raise OutputError("'': expected a folder for the run's files, got an empty path")
        self.folder = OutFolder(self.out, root=root, what="the run's files")
        try:
            self._lock_fd = self.folder.lock(
                ".lock", f"{self.out}: another run is writing into this folder; choose another --out"
            )
        except BaseException:
            self.folder.close()
            raise

    def _unlock(self) -> None:
        if self._lock_fd >= 0:
            os.close(self._lock_fd)  # the lock goes with the descriptor (also when the process dies)
            self._lock_fd = -1
        folder = getattr(self, "folder", None)
        if folder is not None:
            folder.close()

    def __del__(self) -> None:
        self._unlock()

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        sc = sim.scenario
        self._file = self.folder.atomic("run.mcap")
        self._tmp = self._file.path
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
            # what the scenario's controller adds to the paper's law (none for a controller passed in)
            "controller_additions": json.dumps(
                controller_additions(sc.controller) if sim.controller_name == sc.controller.kind else []
            ),
            "duration_s": sc.duration_s,
            "versions": json.dumps(versions()),
        }
        self.log = RunLog(
            self._file.file, run_meta, scenario_to_toml(sc), Recorder.frames(sc), live=self.live,
            sensing=getattr(sim, "sensing", None) is not None,
        )  # fmt: skip
        self.recorder = Recorder(self.log, sc, tick)
        assert tick.world is not None
        self.recorder.setup(0.0, tick.world.obstacle_center)
        self.log.event(
            0.0, f"run started: scenario {sc.name}, seed {sim.seed}, controller {sim.controller_name}"
        )
        self.on_tick(sim, tick)

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        log, rec = self.log, self.recorder
        assert log is not None and rec is not None
        for e in tick.events:
            log.event(e.t, e.text, e.level)
        if tick.log:
            rec.tick(tick)  # its peak_tension: the tick's log_peak_tension
            if tick.sensing is not None:
                log_sensing(log, sim, tick)

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        log, file = self.log, self._file
        if log is None or file is None:
            self._unlock()
            return
        self.log = None
        summary = strict_json(result.summary.to_dict())
        try:
            level = "info" if summary["status"] in ("reached_goal", "timeout") else "error"
            end = float(result.summary.sim_time_s)
            log.event(end, f"run ended: {summary['status']} ({summary['reason']})", level)
            # the wall-clock figures differ run to run: summary.json has them, the log does not
            log.close({k: v for k, v in summary.items() if k not in WALL_CLOCK_FIELDS})
            self.mcap_path = file.commit()
        except OSError as exc:
            # the disk is full or a file size limit was hit: the log is lost, the summary says so
            file.discard()
            # an earlier run's log: never pair it with this summary
            self.folder.unlink("run.mcap")
            self.mcap_path = None
            self.error = f"{self._tmp}: the run's log could not be written ({exc.strerror or exc})"
            summary["reason"] = f"{summary['reason']}; no log: {self.error}"
        try:
            self.summary_path = self.out / "summary.json"
            _write_summary(self.folder, "summary.json", summary)
        except OSError as exc:
            self.summary_path = None
            raise OutputError(
                f"{self.out / 'summary.json'}: could not be written ({exc.strerror or exc})"
            ) from None
        finally:
            self._unlock()
        if self.error:
            raise WriteFailed(self.error)


class ProgressBar:
    """A tqdm bar on stderr (only on a terminal) in simulated seconds, with the real-time factor.

    It counts up to the scenario's duration while the run goes and, when the run ends earlier (the
    goal, a collision, a signal), closes at the run's real end: the bar's total becomes the final
    simulated time, so a finished bar always reads 100 %.
    """

    def __init__(self, desc: str = "", force: bool = False, file: Any = None) -> None:
        self.desc = desc
        self.file = file
        self.enabled = force or sys.stderr.isatty()
        self.bar: Any = None

    def on_reset(self, sim: Simulation, tick: Tick) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        self.bar = tqdm(
            total=float(sim.scenario.duration_s),
            unit="sim s",
            desc=self.desc or sim.scenario.name,
            file=self.file,
            leave=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}{postfix}]",
        )
        self._t0 = time.perf_counter()
        self._shown = 0.0

    def _show(self, t: float) -> None:
        wall = time.perf_counter() - self._t0
        self.bar.n = t
        self.bar.set_postfix_str(f"{t / wall:.0f}× real time" if wall > 0 else "", refresh=False)
        self.bar.refresh()
        self._shown = t

    def on_tick(self, sim: Simulation, tick: Tick) -> None:
        # redrawn once per simulated second: a redraw per tick would cost more than the tick
        if self.bar is not None and tick.t >= self._shown + 1.0:
            self._show(tick.t)

    def on_close(self, sim: Simulation, result: SimResult) -> None:
        if self.bar is not None:
            end = float(result.summary.sim_time_s)
            self.bar.total = max(end, 1e-9)  # the run's real end, not the scenario's full duration
            self._show(end)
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
