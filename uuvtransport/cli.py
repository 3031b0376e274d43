"""The command line: a thin shell over the package's public functions.

Exit status: 0 when the command did its job; 2 for invalid input or
arguments, with one line on stderr naming the file, the key and what was
expected; 1 for anything else, with a message.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import stat
import sys
from pathlib import Path
from typing import NoReturn

from uuvtransport.config.schema import Scenario, ScenarioError, check_value, load_scenario
from uuvtransport.guidance.iff import PlanningError

__all__ = ["main"]

FPS_RANGE = (1.0, 240.0)  # render --fps, frames per simulated second (a video player's range)
MAX_PLAN_STEPS = 200_000  # plan: waypoints kept (10,000 s at 20 Hz); a capped far goal peaks at ~300 MB RSS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # one line, no usage dump: bad arguments are bad input like any other
        self.exit(2, f"uuvtransport: error: {message}\n")


def _out_dir(value: str, flag: str) -> Path:
    """An output folder: refused (before any work) if empty, a file, a device, or below a file."""
    if not value:
        raise ScenarioError(flag, "", "expected a folder, got an empty path")
    p = Path(value)
    if p.exists() and not p.is_dir():
        raise ScenarioError(flag, "", f"expected a folder, got the file {value}")
    _no_file_above(p, flag)
    return p


def _out_file(value: str, flag: str) -> Path:
    """An output file: refused if empty, a folder, not a regular file (/dev/null), or below a file."""
    if not value:
        raise ScenarioError(flag, "", "expected a file path, got an empty path")
    p = Path(value)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except (OSError, ValueError) as exc:
        why = exc.__class__.__name__
        raise ScenarioError(flag, "", f"cannot use {value!r} as an output file ({why})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise ScenarioError(flag, "", f"expected a file path, got the folder {value}")
    if st is not None and not stat.S_ISREG(st.st_mode):
        # the writers write a temporary file beside it and rename: that would replace a device
        raise ScenarioError(flag, "", f"expected a regular file path, got {value} (a device or pipe)")
    _no_file_above(p.parent, flag)
    return p


def _no_file_above(p: Path, flag: str) -> None:
    for q in (p, *p.parents):
        if q.exists():
            if not q.is_dir():
                raise ScenarioError(flag, "", f"expected a path in a folder, but {q} is a file")
            return


def _cmd_run(args: argparse.Namespace) -> int:
    _out_dir(args.out, "--out")
    sc = load_scenario(args.scenario)
    # the same types and ranges as the file's duration_s and seed
    if args.duration is not None:
        check_value(Scenario, "duration_s", args.duration, "--duration")
    if args.seed is not None:
        check_value(Scenario, "seed", args.seed, "--seed")
    from uuvtransport.sim.loop import run

    result = run(
        sc,
        args.out,
        video=Path(args.out) / "run.mp4" if args.video else None,
        seed=args.seed,
        duration=args.duration,
        progress=True,
        command_line=shlex.join(["uuvtransport", *sys.argv[1:]]),
    )
    s = result.summary
    rows = [
        ("status", s["status"]),
        ("reason", s["reason"]),
        ("sim time", f"{s['sim_time_s']:.1f} s"),
        ("wall time", f"{s['wall_time_s']:.2f} s ({s['realtime_factor']:.0f}× real time)"),
        ("settling time", _fmt(s["settling_time_s"], "s")),
        ("max |e| after settling", _fmt(s["max_abs_edge_error_after_settling_m"], "m")),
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
    print(f"  {'wrote':<{width}}  {result.mcap_path}, {result.summary_path}")
    # a diverged run is a failure of the tool, not an outcome of the scenario: say so in the exit status
    return 1 if s["status"] == "diverged" else 0


def _first_line(exc: BaseException) -> str:
    """An exception's message as one line (MuJoCo's compiler errors run to several)."""
    lines = [x.strip() for x in str(exc).splitlines() if x.strip()]
    return lines[0] if lines else exc.__class__.__name__


def _fmt(x: float | None, unit: str) -> str:
    return "n/a" if x is None else f"{x:.3f} {unit}"


def _preflight(sc: Scenario) -> None:
    """What `run` does before its first step, without stepping: the initial state, the compiled
    scene at its start keyframe, the controller and the guidance (the planner's start and goal checks).

    Raises:
        PlanningError: the start or the goal lies inside an (inflated) obstacle.
        ValueError: MuJoCo refuses the scene.
    """
    import mujoco
    import numpy as np

    from uuvtransport.guidance.planner import Guidance
    from uuvtransport.model.scene import build_scene
    from uuvtransport.sim.build import initial_state, make_controller

    scene = build_scene(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.model.key("start").id)
    mujoco.mj_forward(scene.model, data)
    make_controller(sc).reset(sc.seed)
    Guidance(sc)


def _cmd_check(args: argparse.Namespace) -> int:
    for path in args.scenarios:
        sc = load_scenario(path)
        try:
            _preflight(sc)
        except PlanningError as exc:
            raise ScenarioError(sc.source, "planner", str(exc)) from None
        except ValueError as exc:  # MuJoCo's compiler
            raise ScenarioError(sc.source, "", f"MuJoCo refuses the scene ({_first_line(exc)})") from None
        print(
            f"{path}: ok ({sc.name}: {len(sc.obstacles)} obstacles, {len(sc.events)} events, "
            f"controller {sc.controller.kind})"
        )
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    _out_file(args.output, "--output")
    sc = load_scenario(args.scenario)
    import numpy as np

    from uuvtransport.model.scene import build_spec
    from uuvtransport.sim.build import initial_state

    spec = build_spec(sc, initial_state(sc, np.random.default_rng(sc.seed)))
    spec.compile()
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(spec.to_xml())
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    _out_file(args.output, "--output")
    sc = load_scenario(args.scenario)
    from uuvtransport.guidance.planner import plan_offline
    from uuvtransport.viz.plan_figure import draw_plan

    # the offline plan keeps every waypoint: bound it (a far goal grew ~60 MiB/s)
    dt = 1.0 / sc.sim.control_rate_hz
    cap_s = MAX_PLAN_STEPS * dt
    path, scales, shapes = plan_offline(sc, max_time_s=min(sc.duration_s, cap_s))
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
        args.output,
        scales=scales,
        shapes=shapes,
        title=f"{sc.name}: IFF path ({path.status}, {path.times[-1]:.0f} s, "
        f"scale {scales.min():.2f}-{scales.max():.2f})",
    )
    print(
        f"{sc.name}: {path.status} ({path.reason}); {len(path.times)} waypoints, "
        f"scale down to {scales.min():.2f}; wrote {out}"
    )
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    if args.save is not None:
        _out_file(args.save, "--save")
    from uuvtransport.viz.replay import replay

    out = replay(args.mcap, save=args.save, spawn=args.spawn or args.save is None)
    if out:
        print(f"wrote {out}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    lo, hi = FPS_RANGE
    if not (math.isfinite(args.fps) and lo <= args.fps <= hi):
        raise ScenarioError("--fps", "", f"expected frames per second in [{lo:g}, {hi:g}], got {args.fps:g}")
    _out_file(args.output, "--output")
    from uuvtransport.viz.render import render

    st = render(
        args.mcap,
        args.output,
        width=args.width,
        height=args.height,
        fps=args.fps,
        camera=args.camera,
        progress=sys.stderr.isatty(),
    )
    print(f"wrote {st.path}: {st.frames} frames in {st.seconds:.1f} s ({st.fps:.0f} frames/s)")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    _out_dir(args.output, "--output")
    from uuvtransport.viz.plot import plot

    for path in plot(args.mcap, args.output):
        print(f"wrote {path}")
    return 0


def _log_path(value: str) -> str:
    """An existing run log (checked before any output is made)."""
    if not Path(value).is_file():
        raise ScenarioError(value, "", "no such run log (expected the run.mcap a run wrote)")
    return value


def _planner_obstacles(sc):  # noqa: ANN001, ANN202 - small adapter
    from uuvtransport.guidance.planner import planner_obstacle

    return [planner_obstacle(o) for o in sc.obstacles]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `uuvtransport` console script."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["regression"]:
        # the suite has its own options (uuvtransport.regression.suite); hand them over whole
        from uuvtransport.regression.suite import main as regression_main

        return int(regression_main(argv[1:]))
    parser = _Parser(prog="uuvtransport", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("run", help="run a scenario headless; writes DIR/run.mcap and DIR/summary.json")
    p.add_argument(
        "scenario", nargs="?", default="single_lift", help="file or shipped name (default single_lift)"
    )
    p.add_argument("--out", default="runs/latest", help="output folder (default runs/latest)")
    p.add_argument("--seed", type=int, default=None, help="overrides the scenario's seed")
    p.add_argument("--duration", type=float, default=None, help="overrides the scenario's duration, s")
    p.add_argument("--video", action="store_true", help="also render DIR/run.mp4 while running (EGL)")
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
    p.add_argument("--camera", default="follow", help="'follow' (default) or a camera named in the model")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("plot", help="paper-style figures (PNG) from a run's log")
    p.add_argument("mcap")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=_cmd_plot)

    sub.add_parser("regression", help="the cable-tension regression suite (see uuvtransport regression -h)")

    p = sub.add_parser("plan", help="draw the planned path among the obstacles (PNG)")
    p.add_argument("scenario")
    p.add_argument("-o", "--output", required=True)
    p.set_defaults(func=_cmd_plan)

    args = parser.parse_args(argv)
    try:
        if hasattr(args, "mcap"):
            _log_path(args.mcap)
        return int(args.func(args))
    except ScenarioError as exc:
        print(f"uuvtransport: error: {exc}", file=sys.stderr)
        return 2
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
    except KeyboardInterrupt:
        print("uuvtransport: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the contract: exit 1 with a message
        print(f"uuvtransport: {exc.__class__.__name__}: {_first_line(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
