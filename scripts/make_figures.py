"""The pictures in docs/figures/: camera frames and figures of short real runs, from their logs.

    PYTHONPATH=. python scripts/make_figures.py [--duration 60] [--out docs/figures] [--runs DIR]

Runs single_lift and dynamic_obstacles for --duration simulated seconds (`uuvtransport run NAME
--duration D --out DIR`), then from each log writes a 640×360 frame of each camera (follow,
overview, side; `viz.render.LogFrames`, the renderer's own drawing, overlays on) and the
figures (`viz.plot.plot`, 100 dpi), and the IFF plan of each scenario (`uuvtransport plan`).
Needs EGL for the frames (MUJOCO_GL=egl; Mesa works). Nothing is re-simulated for the pictures.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

SCENARIOS = ("single_lift", "dynamic_obstacles")
CAMERAS = ("follow", "overview", "side")
# all figures of the scenario with obstacles that move; the three that differ most for the other
FIGURES = {
    "dynamic_obstacles": None,
    "single_lift": ["trajectory_xy", "edge_errors", "tensions"],
}
WIDTH, HEIGHT = 640, 360
FIGURE_DPI = 100


def _cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "uuvtransport.cli", *args], check=True, stdout=subprocess.DEVNULL)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per run (default 60)")
    ap.add_argument("--out", type=Path, default=Path("docs/figures"), help="folder for the pictures")
    ap.add_argument("--runs", type=Path, default=Path("runs/figures"), help="folder for the runs' logs")
    args = ap.parse_args(argv)

    import numpy as np
    from PIL import Image

    from uuvtransport.viz.plot import plot
    from uuvtransport.viz.render import LogFrames

    args.out.mkdir(parents=True, exist_ok=True)
    for name in SCENARIOS:
        run_dir = args.runs / name
        _cli("run", name, "--duration", f"{args.duration:g}", "--out", str(run_dir))
        mcap = run_dir / "run.mcap"
        for cam in CAMERAS:
            lf = LogFrames(mcap, WIDTH, HEIGHT, cam)
            try:
                # three quarters through: the trail shows where the formation came from
                tq = lf.t0 + 0.75 * (lf.t1 - lf.t0)
                rgb = np.asarray(lf.frame(tq))
            finally:
                lf.close()
            path = args.out / f"{name}_{cam}.png"
            Image.fromarray(rgb).save(path, optimize=True)
            print(f"wrote {path}")
        for path in plot(mcap, args.out / name, verbose=False, only=FIGURES[name], dpi=FIGURE_DPI):
            print(f"wrote {path}")
        plan = args.out / f"{name}_plan.png"
        _cli("plan", name, "-o", str(plan))
        print(f"wrote {plan}")
    total = sum(p.stat().st_size for p in args.out.rglob("*") if p.is_file())
    print(f"{args.out}: {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
