"""A sweep's results: a write-ahead log of finished runs (DIR/runs.jsonl) and DIR/results.parquet.

Each finished run is appended to runs.jsonl as one line and flushed to disk before the next, so a
killed sweep loses only the runs in flight; a torn last line is ignored. results.parquet is made
from the log (one row per run of the sweep, in the sweep's order) and rewritten whole, atomically.

Columns of results.parquet, in order:

- one per axis, named as its key (`controller.kind`, `seed`, ...; `sample` for random sweeps);
- `run_id`, `status` (the summary's, "error" for a run that raised, "failed" for a dead worker),
  `error` (the exception's text, "" when none), `wall_s` (the run's wall time in its worker, s);
- every scalar figure of `Summary` under its own name (`settling_time_s`, `rms_edge_error_m`,
  `max_cable_tension_n`, ...; null where the figure does not exist), except one an axis already names;
- the lists as JSON text (`cables`, `events`, `cable_breaks`), the versions the run used as JSON text
  (`versions`: {distribution: version}, as summary.json), the sensing's figures as JSON text
  (`sensing`: summary.json's key; null for a run with sensing off), and counts and roll-ups of the lists:
  `n_cable_breaks`, `n_events`, `events_recovered` (every event's `recovery_time_s` is set; null
  without events), `max_recovery_time_s`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from uuvtransport.errors import WriteFailed
from uuvtransport.io.safe import OutFolder
from uuvtransport.sim.summary import Summary, strict_json
from uuvtransport.sweep.engine import RunRecord

__all__ = ["RETRY_STATUSES", "Wal", "read_wal", "row_of", "write_parquet", "read_rows", "SUMMARY_LISTS"]

# a run that ended this way is run again by a resumed sweep (it says nothing about the scenario)
RETRY_STATUSES = ("interrupted", "failed")
SUMMARY_LISTS = ("cable_breaks", "cables", "events", "versions", "sensing")
_SUMMARY_FIELDS = [f.name for f in dataclasses.fields(Summary)]


class Wal:
    """Appends finished runs to DIR/runs.jsonl, one fsynced line each (one `write` of the whole line).

    Opened through `io.safe`: a regular file in the folder, never through a symbolic link.

    Args:
        path: DIR/runs.jsonl (with `folder` None), or its name in `folder`.
        folder: the sweep's folder, held open (`io.safe.OutFolder`).

    Raises:
        OutputError: runs.jsonl is a link, a folder, a FIFO or a device.
        WriteFailed: an append failed (a full disk): the message names the file.
    """

    def __init__(self, path: str | Path, folder: OutFolder | None = None) -> None:
        self.path = Path(path) if folder is None else folder.path / Path(path).name
        self._own = folder is None
        self._folder = OutFolder(self.path.parent, follow=True) if folder is None else folder
        self._fd = self._folder.open_append(self.path.name)
        # a torn last line (a killed sweep) must not swallow the next record: start on a new line
        size = os.fstat(self._fd).st_size
        if size > 0 and os.pread(self._fd, 1, size - 1) != b"\n":
            self._write(b"\n")

    def _write(self, data: bytes) -> None:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self._fd, view) :]
            os.fsync(self._fd)
        except OSError as exc:
            raise WriteFailed(f"{self.path}: could not be written ({exc.strerror or exc})") from None

    def append(self, rec: RunRecord, axes: Mapping[str, Any]) -> dict[str, Any]:
        line = {"run_id": rec.tag, "axes": dict(axes), **dataclasses.asdict(rec)}
        del line["tag"]
        line = strict_json(line)
        self._write((json.dumps(line, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8"))
        return line

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1
        if self._own:
            self._folder.close()

    def __enter__(self) -> Wal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _is_record(rec: Any) -> bool:
    """A runs.jsonl record as `Wal.append` writes it: a line that parses but lacks a field (edited by
    hand, written by another version) is no result, and its run runs again."""
    if not (isinstance(rec, dict) and isinstance(rec.get("run_id"), str)):
        return False
    wall = rec.get("wall_s")
    return (
        isinstance(rec.get("status"), str)
        and isinstance(wall, int | float)
        and not isinstance(wall, bool)
        and isinstance(rec.get("axes", {}), dict)
        and isinstance(rec.get("summary"), dict | None)
        and isinstance(rec.get("error", ""), str | None)
    )


def read_wal(path: str | Path, folder: OutFolder | None = None) -> dict[str, dict[str, Any]]:
    """run id -> its last record in runs.jsonl (unreadable lines, a torn last one, and records that
    lack `status`, `wall_s` or another field are skipped: those runs run again).

    Raises:
        OutputError: runs.jsonl is a symbolic link, a FIFO or a device (never read through).
    """
    out: dict[str, dict[str, Any]] = {}
    p = Path(path)
    if folder is not None:
        raw = folder.read_bytes(p.name)
    elif p.parent.is_dir():
        with OutFolder(p.parent, create=False, follow=True) as fo:
            raw = fo.read_bytes(p.name)
    else:
        raw = None
    if raw is None:
        return out
    for line in raw.decode("utf-8", errors="replace").splitlines():
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            continue
        if _is_record(rec):
            out[rec["run_id"]] = rec
    return out


def row_of(rec: Mapping[str, Any], axis_keys: Sequence[str]) -> dict[str, Any]:
    """One results.parquet row from a runs.jsonl record (see the module's docstring for the columns)."""
    axes = rec.get("axes", {})
    row: dict[str, Any] = {k: axes.get(k) for k in axis_keys}
    row.update(
        run_id=rec["run_id"], status=rec.get("status"), error=rec.get("error") or "", wall_s=rec.get("wall_s")
    )
    s = rec.get("summary") or {}
    for name in _SUMMARY_FIELDS:
        if name in row or name in SUMMARY_LISTS:
            continue
        row[name] = s.get(name)
    for name in SUMMARY_LISTS:
        row[name] = json.dumps(s[name]) if name in s else None
    events = s.get("events")
    breaks = s.get("cable_breaks")
    row["n_cable_breaks"] = len(breaks) if breaks is not None else None
    row["n_events"] = len(events) if events is not None else None
    rec_times = [e.get("recovery_time_s") for e in events or []]
    row["events_recovered"] = all(r is not None for r in rec_times) if rec_times else None
    row["max_recovery_time_s"] = (
        max(rec_times) if rec_times and all(r is not None for r in rec_times) else None  # type: ignore[type-var]
    )
    return row


def _column(values: list[Any]) -> pa.Array:
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        # mixed types (an axis of numbers and strings): the values as JSON text
        return pa.array([None if v is None else json.dumps(v) for v in values], type=pa.string())


def write_parquet(
    path: str | Path, rows: Iterable[Mapping[str, Any]], folder: OutFolder | None = None
) -> pa.Table:
    """Write the rows (all with the same keys) to a Parquet file, atomically (`io.safe`: a new
    exclusive temporary, fsynced, renamed over it; an earlier file stays whole if this one fails).

    Raises:
        WriteFailed: the file could not be written (a full disk): the message names it.
    """
    rows = list(rows)
    names = list(rows[0]) if rows else ["run_id", "status", "error", "wall_s"]
    table = pa.table({n: _column([r.get(n) for r in rows]) for n in names})
    p = Path(path)
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = stack.enter_context(OutFolder(p.parent, follow=True))
        out = folder.atomic(p.name)
        try:
            pq.write_table(table, out.file)
        except OSError as exc:
            out.discard()
            raise WriteFailed(
                f"{folder.path / p.name}: could not be written ({exc.strerror or exc})"
            ) from None
        except BaseException:
            out.discard()
            raise
        out.commit()
    return table


def read_rows(path: str | Path) -> list[dict[str, Any]]:
    """results.parquet's rows as dicts."""
    return pq.read_table(path).to_pylist()
