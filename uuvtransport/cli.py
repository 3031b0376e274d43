"""The command line: a thin shell over the package's public functions.

Exit status: 0 when the command did its job; 2 for invalid input or
arguments, with one line on stderr naming the file, the key and what was
expected; 1 for anything else, with a message.
"""

from __future__ import annotations

import os

# OpenBLAS's thread pool spin-waits: on a shared or small machine one thread costs the same wall time
# and less CPU (a 200 s run: 22 % less CPU, issue 23), and the kernels' matrices are a few dozen
# entries. Set here, before numpy loads OpenBLAS; a user's own OPENBLAS_NUM_THREADS wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
# MuJoCo picks its OpenGL backend from MUJOCO_GL when `mujoco` is first imported: off-screen EGL for
# render and run --video, before anything imports mujoco (viz/gl.py); a user's own choice wins
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import math  # noqa: E402
import shlex  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, NoReturn  # noqa: E402

from uuvtransport import signals  # noqa: E402
from uuvtransport.config.outputs import check_out_dir, check_out_file  # noqa: E402
from uuvtransport.config.schema import Scenario, ScenarioError, check_value, load_scenario  # noqa: E402
from uuvtransport.errors import OutputError, PlanningError, WriteFailed  # noqa: E402
from uuvtransport.io import safe  # noqa: E402
from uuvtransport.regression import command as regression_command  # noqa: E402

__all__ = ["main"]

FPS_RANGE = (1.0, 240.0)  # render --fps, frames per simulated second (a video player's range)
PIXELS_RANGE = (16, 8192)  # render --width/--height: even (H.264 4:2:0); viz.render.MAX_PIXELS
MAX_PLAN_STEPS = 200_000  # plan: waypoints kept (10,000 s at 20 Hz); a capped far goal peaks at ~300 MB RSS


class _Version(argparse.Action):
    """`--version`: the package's and MuJoCo's versions (MuJoCo imported only when asked)."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print uuvtransport's and MuJoCo's versions")

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> None:
        import platform

        import mujoco

        from uuvtransport import __version__

        print(f"uuvtransport {__version__} (MuJoCo {mujoco.__version__}, Python {platform.python_version()})")
        parser.exit(0)


class _Parser(argparse.ArgumentParser):
    """One line on a bad argument, no usage dump: bad arguments are bad input like any other.
    `error_prefix`: the line's prefix (default `uuvtransport`)."""

    def __init__(self, *args: Any, error_prefix: str = "uuvtransport", **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._error_prefix = error_prefix

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self._error_prefix}: error: {message}\n")


def _cmd_run(args: argparse.Namespace) -> int:
    check_out_dir(args.out, "--out")
    sc = load_scenario(args.scenario)
    # the same types and ranges as the file's duration_s and seed
    if args.duration is not None:
        check_value(Scenario, "duration_s", args.duration, "--duration")
    if args.seed is not None:
        check_value(Scenario, "seed", args.seed, "--seed")
    address = _live_address(args.live) if args.live is not None else None
    from uuvtransport.kernels import warm_up

    warm_up(notify=lambda line: print(f"uuvtransport: {line}", file=sys.stderr, flush=True))

    observers: list[Any] = [_VideoObserver(Path(args.out) / "run.mp4")] if args.video else []
    live = _live_server(*address) if address is not None else None
    stream = _rerun_stream(args.rerun_url) if args.rerun or args.rerun_url else None
    if stream is not None:
        observers.append(stream)
    try:
        result = _run(args, sc, observers, live)
    finally:
        if live is not None:
            live.close()
    if live is not None and live.error:
        print(f"uuvtransport: warning: {live.error}", file=sys.stderr)
    if stream is not None and stream.error:
        print(f"uuvtransport: warning: {stream.error}", file=sys.stderr)
    return _report(args, result, observers)


def _live_address(value: str) -> tuple[str, int]:
    from uuvtransport.io.live import parse_address

    try:
        return parse_address(value)
    except ValueError as exc:
        raise ScenarioError("--live", "", str(exc)) from None


def _live_server(host: str, port: int) -> Any:
    """The live view's server, or None with one warning line: a live view never costs the run."""
    from uuvtransport.io.live import LiveServer, LiveUnavailable

    try:
        server = LiveServer.start(host, port)
    except LiveUnavailable as exc:
        print(f"uuvtransport: warning: no live view: {exc}; the run goes on", file=sys.stderr, flush=True)
        return None
    print(
        f"uuvtransport: live view on {server.address} (Foxglove: open a WebSocket connection)",
        file=sys.stderr,
        flush=True,
    )
    return server


def _rerun_stream(address: str | None) -> Any:
    """The stream to a running Rerun viewer, or None with one warning line."""
    from uuvtransport.viz.stream import RerunStream, StreamUnavailable, viewer_url

    url = viewer_url(address)
    try:
        return RerunStream.connect(url)
    except StreamUnavailable as exc:
        print(f"uuvtransport: warning: no Rerun stream: {exc}; the run goes on", file=sys.stderr, flush=True)
        return None


def _run(args: argparse.Namespace, sc: Scenario, observers: list[Any], live: Any) -> Any:
    from uuvtransport.sim.loop import run

    return run(
        sc,
        args.out,
        observers=observers,
        trace=False,  # the command line writes the summary and the log; it needs no per-tick trace
        seed=args.seed,
        duration=args.duration,
        progress=True,
        command_line=shlex.join(["uuvtransport", *args.argv]),
        live=live,
    )


def _report(args: argparse.Namespace, result: Any, observers: list[Any]) -> int:
    s = result.summary
    if args.video and observers[0].error:
        print(f"uuvtransport: warning: {observers[0].error}", file=sys.stderr)
    adds = s.get("controller_additions") or []
    rows = [
        ("status", s["status"]),
        ("reason", s["reason"]),
        ("sim time", f"{s['sim_time_s']:.1f} s"),
        ("wall time", f"{s['wall_time_s']:.2f} s ({s['realtime_factor']:.0f}× real time)"),
        ("controller", s["controller"] + (f" + {len(adds)} additions (summary.json)" if adds else "")),
        # summary.json's names: the first pair over the whole run, the second outside planned
        # reconfigurations (while the formation's scale changes and 5 s after)
        ("settling_time_s", _fmt(s["settling_time_s"], "s")),
        ("max_abs_edge_error_after_settling_m", _fmt(s["max_abs_edge_error_after_settling_m"], "m")),
        (
            "settling_time_outside_reconfig_s",
            _fmt(s["settling_time_outside_reconfig_s"], "s") + " (outside planned reconfigurations)",
        ),
        (
            "max_abs_edge_error_outside_reconfig_m",
            _fmt(s["max_abs_edge_error_outside_reconfig_m"], "m") + " (outside planned reconfigurations)",
        ),
        ("rms edge error", _fmt(s["rms_edge_error_m"], "m")),
        ("goal distance", _fmt(s["final_goal_distance_m"], "m")),
        ("min clearance", _fmt(s["min_obstacle_clearance_m"], "m")),
        ("collisions", str(s["collisions"])),
        ("max cable tension", _fmt(s["max_cable_tension_n"], "N")),
        ("slack events", str(s["slack_events"])),
        ("max payload swing", _fmt(s["max_payload_swing_deg"], "deg")),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    wrote = [str(p) for p in (result.mcap_path, result.summary_path) if p is not None]
    if args.video and observers[0].error is None:
        wrote.append(str(observers[0].path))
    print(f"  {'wrote':<{width}}  {', '.join(wrote)}")
    if s["status"] == "interrupted":
        # a scheduler must not read an interrupted job as done: 128 + the signal's number
        for sig in signals.STOP_SIGNALS:
            if s["reason"].startswith(sig.name):
                return signals.exit_status(sig)
        return signals.exit_status(signal.SIGINT)
    # a diverged run is a failure of the tool, not an outcome of the scenario: say so in the exit status
    return 1 if s["status"] == "diverged" else 0


class _VideoObserver:
    """Renders DIR/run.mp4 as the run goes (off-screen, EGL): viz's VideoWriter, a plain observer that
    poses its own model of the scenario from each Tick.

    A video that cannot be made (no EGL) never costs the run: the error is kept and reported, and the
    log and summary are written as without --video.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.writer: Any = None
        self.error: str | None = None

    def on_reset(self, sim: Any, tick: Any) -> None:
        try:
            from uuvtransport.model.scene import build_scene
            from uuvtransport.viz.render import VideoWriter  # lazily: plain runs need no GL

            self.writer = VideoWriter(build_scene(sim.scenario).model, self.path, scenario=sim.scenario)
            self.writer.on_reset(sim, tick)
        except Exception as exc:  # noqa: BLE001 - reported after the run
            self.writer, self.error = None, f"{self.path}: no video ({_first_line(exc)[:200]})"

    def on_tick(self, sim: Any, tick: Any) -> None:
        if self.writer is not None:
            try:
                self.writer.on_tick(sim, tick)
            except Exception as exc:  # noqa: BLE001
                self.writer, self.error = None, f"{self.path}: video stopped ({_first_line(exc)[:200]})"

    def on_close(self, sim: Any, result: Any) -> None:
        if self.writer is not None:
            try:
                self.writer.on_close(sim, result)
            except Exception as exc:  # noqa: BLE001
                self.error = f"{self.path}: video not finished ({_first_line(exc)[:200]})"


def _one_line(exc: BaseException) -> str:
    return (str(exc).splitlines() or [exc.__class__.__name__])[0][:200]


def _first_line(exc: BaseException) -> str:
    """An exception's message as one line (MuJoCo's compiler errors run to several)."""
    lines = [x.strip() for x in str(exc).splitlines() if x.strip()]
    return lines[0] if lines else exc.__class__.__name__


def _fmt(x: float | None, unit: str) -> str:
    return "n/a" if x is None else f"{x:.3f} {unit}"


def _preflight(sc: Scenario) -> None:
    """What `run` does before its first step, without stepping: the parts from the scenario, the
    compiled scene at its start keyframe and the first tick (measure, plan, control).

    Raises:
        PlanningError: the start or the goal lies inside an (inflated) obstacle.
        ValueError: MuJoCo refuses the scene.
    """
    from uuvtransport.sim.simulation import Simulation

    Simulation(sc).reset(sc.seed)


def _cmd_check(args: argparse.Namespace) -> int:
    """Every file is checked and reported, a line each (a bad one does not hide the ones after it);
    exit 2 if any is bad."""
    bad = 0
    for path in args.scenarios:
        try:
            sc = _check_one(path)
        except ScenarioError as exc:
            print(f"uuvtransport: error: {exc}", file=sys.stderr, flush=True)
            bad += 1
            continue
        print(
            f"{path}: ok ({sc.name}: {len(sc.obstacles)} obstacles, {len(sc.events)} events, "
            f"controller {sc.controller.kind})",
            flush=True,
        )
    return 2 if bad else 0


def _check_one(path: str) -> Scenario:
    sc = load_scenario(path)
    try:
        _preflight(sc)
    except PlanningError as exc:
        raise ScenarioError(sc.source, "planner", str(exc)) from None
    except ValueError as exc:  # MuJoCo's compiler
        raise ScenarioError(sc.source, "", f"MuJoCo refuses the scene ({_first_line(exc)})") from None
    return sc


def _cmd_export(args: argparse.Namespace) -> int:
    check_out_file(args.output, "--output")
    sc = load_scenario(args.scenario)
    import numpy as np

    from uuvtransport.model.scene import build_scene, build_spec
    from uuvtransport.sim import physics
    from uuvtransport.sim.build import initial_state

    init = initial_state(sc, np.random.default_rng(sc.seed))
    spec = build_spec(sc, init)
    physics.export_terms(spec, build_scene(sc, init), sc)
    text = f"<!-- {physics.EXPORT_NOTE} -->\n"
    if sc.cable.segments:  # plain MuJoCo runs the lines without their water (issue 22)
        from uuvtransport.sim import cable_line

        text += f"<!-- {cable_line.EXPORT_NOTE} -->\n"
    # every body's inertial written as compiled: MuJoCo's writer otherwise drops an explicit inertial
    # of a body without geoms (the cable nodes), and the file would not load (mujoco#2370)
    spec.compiler.saveinertial = True
    spec.compile()
    out = Path(args.output)
    safe.write_text(out, text + spec.to_xml())  # a new exclusive temporary, renamed when whole
    print(f"wrote {out}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    check_out_file(args.output, "--output")
    sc = load_scenario(args.scenario)
    from uuvtransport.sim.build import plan_offline
    from uuvtransport.viz.plan_figure import draw_plan

    # the offline plan keeps every waypoint: bound it (a far goal grew ~60 MiB/s)
    dt = 1.0 / sc.sim.control_rate_hz
    cap_s = MAX_PLAN_STEPS * dt
    path, scales, shapes = plan_offline(sc, max_time_s=min(sc.duration_s, cap_s))
    out = Path(args.output)
    if args.format is not None:
        out = out.with_suffix(f".{args.format}")
    if path.status != "reached_goal" and sc.duration_s > cap_s:
        raise ScenarioError(
            sc.source,
            "duration_s",
            f"plan keeps at most {MAX_PLAN_STEPS} waypoints ({cap_s:g} s at {sc.sim.control_rate_hz:g} Hz) "
            f"and the goal was not reached within them; expected a goal nearer the start",
        )
    out = draw_plan(
        path,
        _planner_obstacles(sc),
        out,
        scales=scales,
        shapes=shapes,
        title=f"{sc.name}: IFF path",
        fmt=args.format or (out.suffix.lstrip(".") or "png"),
    )
    print(
        f"{sc.name}: {path.status} ({path.reason}); {len(path.times)} waypoints, "
        f"scale down to {scales.min():.2f}; wrote {out}"
    )
    return 0


def _cmd_regression(args: argparse.Namespace) -> int:
    from uuvtransport.regression.suite import run as run_regression

    return run_regression(args)


def _cmd_replay(args: argparse.Namespace) -> int:
    if args.save is not None:
        check_out_file(args.save, "--save")
    from uuvtransport.viz.replay import replay

    out = replay(args.mcap, save=args.save, spawn=args.spawn or args.save is None)
    if out:
        print(f"wrote {out}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    lo, hi = FPS_RANGE
    if not (math.isfinite(args.fps) and lo <= args.fps <= hi):
        raise ScenarioError("--fps", "", f"expected frames per second in [{lo:g}, {hi:g}], got {args.fps:g}")
    lo_px, hi_px = PIXELS_RANGE
    for flag, v in (("--width", args.width), ("--height", args.height)):
        if not (lo_px <= v <= hi_px and v % 2 == 0):
            # H.264 4:2:0 needs even sizes; past the top the off-screen buffer and encoder give up
            raise ScenarioError(flag, "", f"expected an even number of pixels in [{lo_px}, {hi_px}], got {v}")
    check_out_file(args.output, "--output")
    from uuvtransport.viz.render import render

    st = render(
        args.mcap,
        args.output,
        width=args.width,
        height=args.height,
        fps=args.fps,
        camera=args.camera,
        progress=sys.stderr.isatty(),
        overlays=args.overlays,
    )
    print(f"wrote {st.path}: {st.frames} frames in {st.seconds:.1f} s ({st.fps:.0f} frames/s)")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    check_out_dir(args.output, "--output")
    from uuvtransport.viz.plot import plot

    for path in plot(args.mcap, args.output, fmt=args.format):
        print(f"wrote {path}")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from uuvtransport.sweep.runner import run_sweep

    check_out_dir(args.out, "--out")
    if args.workers is not None and args.workers < 1:
        raise ScenarioError("--workers", "", f"expected a number of processes ≥ 1, got {args.workers}")
    try:
        res = run_sweep(args.sweep, args.out, workers=args.workers, ray=args.ray, mcap=args.keep_mcap)
    except signals.Interrupted as exc:
        if exc.result is not None:  # what was kept: the runs that finished, in the table
            _print_sweep(exc.result)
        raise
    _print_sweep(res)
    return 0


def _print_sweep(res: Any) -> None:
    counts = ", ".join(f"{k} {n}" for k, n in sorted(res.statuses.items()))
    print(f"{len(res.rows)} runs ({res.ran} run now, {res.skipped} found done): {counts}")
    print(f"wrote {res.parquet}" + (f" and {res.figure}" if res.figure else ""))


def _cmd_validate(args: argparse.Namespace) -> int:
    # the report paths before any case runs (minutes): an empty or unusable path is bad input
    if args.json is not None:
        check_out_file(args.json, "--json")
    if args.md_file is not None:
        check_out_file(args.md_file, "--md")
    if args.crosscheck:
        from uuvtransport.validation import crosscheck

        lacking = crosscheck.missing()
        if lacking:
            print(
                f"uuvtransport validate --crosscheck: {', '.join(lacking)} not installed; expected the "
                "'crosscheck' extra: pip install 'uuvtransport[crosscheck]' ('.[crosscheck]' in a checkout)",
                file=sys.stderr,
            )
            return 2
    from uuvtransport.validation.command import main as validate_main

    return validate_main(
        fast=args.fast, json_path=args.json, md_path=args.md_file, crosscheck=args.crosscheck
    )


def _log_path(value: str) -> str:
    """An existing run log (checked before any output is made)."""
    if not Path(value).is_file():
        raise ScenarioError(value, "", "no such run log (expected the run.mcap a run wrote)")
    return value


def _planner_obstacles(sc):  # noqa: ANN001, ANN202 - small adapter
    from uuvtransport.sim.build import planner_obstacle

    return [planner_obstacle(o) for o in sc.obstacles]


def script() -> None:
    """The `uuvtransport` console script: `main` on sys.argv, then exit with its status.

    Once the command has ended, SIGINT, SIGTERM and SIGHUP stay ignored up to the exit itself. After
    `run` (its files written, fsynced and closed by then), the process ends at once, its output
    flushed: the interpreter's teardown would spend ~0.3 s of CPU freeing numba's compiled code and
    MuJoCo's models, a third of a short run's cost (issue 23), and has nothing to finish.
    """
    rc = main(_exiting=True)
    if sys.argv[1:2] == ["run"]:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)
    sys.exit(rc)


def main(argv: list[str] | None = None, *, _exiting: bool = False) -> int:
    """The command line on `argv` (default sys.argv[1:]); returns the exit status.

    Every command holds the one signal policy (`uuvtransport.signals`): SIGINT, SIGTERM or SIGHUP
    ends it with 130, 143 or 129, what is done kept; a second signal changes nothing.
    """
    with signals.policy(keep_ignoring=_exiting):
        try:
            rc = _main(argv)
        except KeyboardInterrupt as exc:  # before the command's own handler (parsing, imports)
            print("uuvtransport: interrupted", file=sys.stderr)
            return _stopped_status(exc)
        got = signals.received()
        if got is not None and rc not in signals.EXIT_STATUS.values():
            # a signal the command took between its steps (deferred) and finished cleanly after
            print("uuvtransport: interrupted", file=sys.stderr)
            return signals.exit_status(got)
        return rc


def _stopped_status(exc: BaseException) -> int:
    if isinstance(exc, signals.Interrupted):
        return exc.exit_status
    got = signals.received()
    return signals.exit_status(got if got is not None else signal.SIGINT)


def _main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = _Parser(prog="uuvtransport", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="run a scenario headless; writes DIR/run.mcap and DIR/summary.json")
    p.add_argument(
        "scenario", nargs="?", default="single_lift", help="file or shipped name (default single_lift)"
    )
    p.add_argument("--out", default="runs/latest", help="output folder (default runs/latest)")
    p.add_argument("--seed", type=int, default=None, help="overrides the scenario's seed")
    p.add_argument("--duration", type=float, default=None, help="overrides the scenario's duration, s")
    p.add_argument("--video", action="store_true", help="also render DIR/run.mp4 while running (EGL)")
    p.add_argument(
        "--live",
        metavar="[HOST:]PORT",
        default=None,
        help="serve the run's channels live over Foxglove's WebSocket protocol (host default 127.0.0.1)",
    )
    p.add_argument("--rerun", action="store_true", help="stream the run to a running Rerun viewer")
    p.add_argument(
        "--rerun-url",
        default=None,
        metavar="URL|[HOST:]PORT",
        help="the viewer for --rerun (default rerun+http://127.0.0.1:9876/relay, a viewer's own)",
    )
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("check", help="validate scenario files")
    p.add_argument("scenarios", nargs="+")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("export-model", help="write the compiled scene as MJCF")
    p.add_argument("scenario")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("replay", help="a run's log as a Rerun recording")
    p.add_argument("mcap")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--save", default=None, help="write OUT.rrd (headless)")
    g.add_argument("--spawn", action="store_true", help="open the Rerun viewer")
    p.set_defaults(func=_cmd_replay)

    p = sub.add_parser("render", help="a run's log as an MP4, off-screen through EGL")
    p.add_argument("mcap")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument(
        "--camera",
        default="follow",
        help="'follow' (default), 'overview' (the whole path and obstacles), 'side' (the formation), "
        "or a camera named in the model",
    )
    p.add_argument("--no-overlays", dest="overlays", action="store_false", help="no time, colour bar, events")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("plot", help="paper-style figures (PNG, SVG or PDF) from a run's log")
    p.add_argument("mcap")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--format", choices=("png", "svg", "pdf"), default="png", help="file format (default png)")
    p.set_defaults(func=_cmd_plot)

    p = sub.add_parser(
        "regression",
        help="the cable-tension regression suite (see uuvtransport regression -h)",
        description=regression_command.DESCRIPTION,
        error_prefix=regression_command.PROG,  # its own messages, as when it ran on its own
    )
    regression_command.add_arguments(p)
    p.set_defaults(func=_cmd_regression, report_extra=p.error)

    p = sub.add_parser(
        "sweep", help="many runs from a sweep file (grid, Monte Carlo) into DIR/results.parquet"
    )
    p.add_argument("sweep", help="the sweep file (TOML; see uuvtransport.sweep.spec)")
    p.add_argument("--out", required=True, help="the sweep's folder; the same folder again resumes")
    p.add_argument("--workers", type=int, default=None, help="processes or Ray CPUs (default: every core)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="run on Ray: a local cluster, or join the one at ADDRESS")  # fmt: skip
    p.add_argument(
        "--mcap", dest="keep_mcap", action="store_true", help="also keep each run's log in DIR/runs/RUN_ID/"
    )
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("plan", help="draw the planned path among the obstacles (PNG, SVG or PDF)")
    p.add_argument("scenario")
    p.add_argument("-o", "--output", required=True)
    p.add_argument(
        "--format",
        choices=("png", "svg", "pdf"),
        default=None,
        help="file format (default: the output's suffix)",
    )
    p.set_defaults(func=_cmd_plan)

    p = sub.add_parser(
        "validate", help="physics cases against analytic values (added mass, buoyancy, tensions, drag)"
    )
    p.add_argument("--fast", action="store_true", help="the shipped timestep only, shorter settling")
    p.add_argument("--json", metavar="FILE", help="write the cases and the added mass as JSON")
    p.add_argument("--md", dest="md_file", metavar="FILE", help="write the table as Markdown")
    p.add_argument(
        "--crosscheck",
        action="store_true",
        help="instead: the cables with mass against MoorDyn and the added mass against Capytaine "
        "(the optional extra 'crosscheck'; docs/validation.md, \"Cross-checks\")",
    )
    p.set_defaults(func=_cmd_validate)

    args, extra = parser.parse_known_args(argv)
    if extra:  # as parse_args says it, by the subcommand that has its own prefix
        getattr(args, "report_extra", parser.error)(f"unrecognized arguments: {' '.join(extra)}")
    args.argv = argv  # the run records its own command line, called in-process or not
    try:
        if hasattr(args, "mcap"):
            _log_path(args.mcap)
        return int(args.func(args))
    except ScenarioError as exc:
        print(f"uuvtransport: error: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        # a folder that cannot be used is bad input (2); a write that failed midway is not (1)
        print(f"uuvtransport: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, WriteFailed) else 2
    except PlanningError as exc:
        # a start or goal inside an obstacle is bad input in the scenario file
        print(f"uuvtransport: error: {getattr(args, 'scenario', '')}: planner: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        if args.func in (_cmd_replay, _cmd_render, _cmd_plot):
            # an unreadable log, an odd image size, an unknown camera: bad input; the path once
            msg = _first_line(exc)
            if not msg.startswith(str(args.mcap)):
                msg = f"{args.mcap}: {msg}"
            print(f"uuvtransport: error: {msg}", file=sys.stderr)
            return 2
        print(f"uuvtransport: {exc.__class__.__name__}: {_first_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print("uuvtransport: interrupted", file=sys.stderr)
        return _stopped_status(exc)
    except Exception as exc:  # noqa: BLE001 - the contract: exit 1 with a message
        print(f"uuvtransport: {exc.__class__.__name__}: {_first_line(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    script()
