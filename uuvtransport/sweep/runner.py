"""`run_sweep`: every run of a sweep file on a local pool or Ray, into DIR/results.parquet (resumable).

    res = run_sweep("sweeps/montecarlo_combined_single.toml", "runs/mc", workers=2)
    res.rows[0]["settling_time_s"]

DIR holds:

- `sweep.json`: the expanded sweep (its runs' ids and axis values);
- `runs.jsonl`: one line per finished run, appended as each finishes (the write-ahead log);
- `results.parquet`: one row per run of the sweep (columns: `uuvtransport.sweep.table`);
- `summary.png`: distributions per axis value (`uuvtransport.sweep.report.figure`);
- `runs/RUN_ID/run.mcap` and `summary.json` with `mcap=True`.

The same sweep into the same DIR runs only what is missing: a run's id is a hash of the base
scenario's text and its overrides; runs that ended `interrupted`, or whose worker died, run again.
"""

from __future__ import annotations

import fcntl
import json
import os
import signal
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from uuvtransport.errors import OutputError
from uuvtransport.sweep.engine import run_items
from uuvtransport.sweep.spec import SweepSpec, load_sweep
from uuvtransport.sweep.table import RETRY_STATUSES, Wal, read_wal, row_of, write_parquet

__all__ = ["SweepResult", "run_sweep"]


@dataclass
class SweepResult:
    """What `run_sweep` returns.

    Attributes:
        spec: the expanded sweep.
        out_dir: its folder; `parquet` = out_dir/results.parquet, `figure` = out_dir/summary.png (or None).
        rows: results.parquet's rows (dicts), in the sweep's order.
        ran / skipped: runs made by this call, and runs found done in the folder.
        wall_s: this call's wall time, s.
    """

    spec: SweepSpec
    out_dir: Path
    parquet: Path
    figure: Path | None
    rows: list[dict[str, Any]] = field(repr=False)
    ran: int = 0
    skipped: int = 0
    wall_s: float = 0.0

    @property
    def statuses(self) -> dict[str, int]:
        return dict(Counter(r["status"] for r in self.rows))


def _lock(out: Path) -> Any:
    f = open(out / ".sweep.lock", "a")  # noqa: SIM115 - held until the sweep ends
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise OutputError(f"{out}: another sweep is running into this folder") from None
    return f


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def run_sweep(
    spec_or_path: SweepSpec | str | Path,
    out_dir: str | Path,
    workers: int | None = None,
    ray: str | bool | None = None,
    *,
    mcap: bool = False,
    progress: bool = True,
    make_figure: bool = True,
) -> SweepResult:
    """Run every run of a sweep that the folder does not hold yet; write the table and the figure.

    Args:
        spec_or_path: a sweep file (validated, every run's scenario included, before any run
            starts) or a `SweepSpec`.
        out_dir: the sweep's folder (created; a folder with an earlier part of the sweep resumes).
        workers: processes (default: every core; 1 runs in this process).
        ray: None for the local pool; "local"/True starts a local Ray cluster; an address joins one.
        mcap: also write each run's run.mcap and summary.json into DIR/runs/RUN_ID/.
        progress: a progress bar with an ETA on stderr.
        make_figure: draw DIR/summary.png.

    Raises:
        ScenarioError: a bad sweep file (nothing has run).
        OutputError: DIR cannot be a folder, or another sweep is running into it.
    """
    t0 = time.perf_counter()
    spec = spec_or_path if isinstance(spec_or_path, SweepSpec) else load_sweep(spec_or_path)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{out}: expected a folder for the sweep's results") from None
    lock = _lock(out)
    restore = []
    if threading.current_thread() is threading.main_thread():
        # SIGTERM and SIGHUP stop a sweep as Ctrl-C does: the runs done so far reach results.parquet
        for sig in (signal.SIGTERM, signal.SIGHUP):
            restore.append((sig, signal.signal(sig, signal.default_int_handler)))
    try:
        _write_json(out / "sweep.json", spec.to_dict())
        wal_path = out / "runs.jsonl"
        done = {k: v for k, v in read_wal(wal_path).items() if v.get("status") not in RETRY_STATUSES}
        todo = [r for r in spec.runs if r.run_id not in done]
        axes = {r.run_id: r.axes for r in todo}
        mcap_root = out / "runs" if mcap else None
        items = [(r.overrides, r.run_id) for r in todo]
        bar = tqdm(
            total=len(spec.runs),
            initial=len(spec.runs) - len(todo),
            desc="sweep",
            unit="run",
            disable=not progress or not todo,
            file=sys.stderr,
            dynamic_ncols=True,
        )
        counts: Counter[str] = Counter()
        try:
            with Wal(wal_path) as wal:
                for rec in run_items(
                    items, base=spec.base_path, out_root=mcap_root, workers=workers, ray=ray
                ):
                    if rec.status == "interrupted":
                        continue  # not a result: a resumed sweep runs it again
                    done[rec.tag] = wal.append(rec, axes[rec.tag])
                    counts[rec.status] += 1
                    bar.set_postfix(counts, refresh=False)
                    bar.update(1)
        finally:
            bar.close()
            rows = [row_of(done[r.run_id], spec.axis_keys) for r in spec.runs if r.run_id in done]
            parquet = out / "results.parquet"
            write_parquet(parquet, rows)
        fig = None
        if make_figure and rows:
            from uuvtransport.sweep.report import figure, figure_axes  # matplotlib only when drawing

            fig = figure(rows, figure_axes(spec.to_dict(), rows), out / "summary.png")
    finally:
        lock.close()
        for sig, old in restore:
            signal.signal(sig, old)
    return SweepResult(
        spec=spec,
        out_dir=out,
        parquet=parquet,
        figure=fig,
        rows=rows,
        ran=sum(counts.values()),
        skipped=len(spec.runs) - len(todo),
        wall_s=time.perf_counter() - t0,
    )
