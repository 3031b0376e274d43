"""Bounded sweeps and the other Low items of issue 27: every bad sweep file, address or output is
refused with exit 2 and one line naming the file and the key, before anything runs or is written;
a full disk names the file and keeps the table; a log record without its fields runs again.

Why the checks are independent: the expected outcome of each case is the contract (exit status 2,
one line, the key) and the file system's state afterwards (what exists, what pyarrow reads back);
the bounds themselves are the stated constants, and each case is built to cross one of them by a
margin (10⁹ seeds against 20 000 runs), not tuned to the implementation.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from uuvtransport.sweep import spec as spec_mod

REPO = Path(__file__).resolve().parents[1]


def _sweep(tmp: Path, body: str, name: str = "s.toml") -> Path:
    f = tmp / name
    f.write_text('base = "single_lift"\n[overrides]\nduration_s = 0.2\n' + body)
    return f


def _refused(r, *expect: str) -> str:
    assert r.code == 2, (r.code, r.err)
    assert len(r.err_lines) == 1, r.err
    assert "Traceback" not in r.err
    for e in expect:
        assert e in r.err_lines[0], (e, r.err_lines[0])
    return r.err_lines[0]


# ---------------------------------------------------------------------------------- the bounds


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ("[grid]\nseed = { range = [0, 1000000000] }\n", "grid.seed"),
        # neither axis alone passes the bound; together they make 40 000 runs
        ('[grid]\nseed = { range = [0, 200] }\n"controller.k_a" = { linspace = [10.0, 30.0, 200] }\n',
         'grid."controller.k_a"'),
        ('[grid]\n"controller.k_a" = { linspace = [10.0, 30.0, 1000000000000] }\n', 'grid."controller.k_a"'),
        ('[random]\nn = 1000000000000\n[random.uniform]\n"controller.k_a" = [10.0, 30.0]\n', "random.n"),
    ],
)  # fmt: skip
def test_a_sweep_past_the_stated_number_of_runs_is_refused_naming_the_key(tmp_path, cli, body, key):
    r = cli("sweep", _sweep(tmp_path, body), "--out", tmp_path / "out")
    _refused(r, "s.toml", key, f"at most {spec_mod.MAX_RUNS} runs")
    assert not (tmp_path / "out").exists()


def test_deep_nesting_is_refused_naming_the_key(tmp_path, cli):
    deep = "[" * 20 + "1" + "]" * 20
    r = cli("sweep", _sweep(tmp_path, f'[grid]\n"controller.k_a" = [{deep}]\n'), "--out", tmp_path / "o")
    _refused(r, 'grid."controller.k_a"', f"nested at most {spec_mod.MAX_VALUE_DEPTH} deep")
    very = "[" * 5000 + "]" * 5000  # deeper than the TOML reader's own recursion
    r = cli("sweep", _sweep(tmp_path, f"[grid]\nx = {very}\n", "v.toml"), "--out", tmp_path / "o")
    _refused(r, "v.toml", "nested")


def test_the_sweep_file_must_be_a_small_regular_file(tmp_path, cli):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # opened, it would block forever
    big = tmp_path / "big.toml"
    big.write_text('base = "single_lift"\n' + "# padding\n" * 200_000)
    for f in (fifo, Path("/dev/zero"), tmp_path, big):
        _refused(cli("sweep", f, "--out", tmp_path / "out"), str(f), "expected a")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("body", "key", "expected"),
    [
        ('[grid]\n"controller.k_a" = [14, 14.0]\n', 'grid."controller.k_a"', "same value"),
        ("[grid]\nseed = { range = [true, 3] }\n", "grid.seed", "integers"),
        ('[grid]\n"controller.k_a" = { linspace = [0.0, inf, 3] }\n', 'grid."controller.k_a"', "finite"),
        ('[grid]\n"controller.k_a" = { linspace = [-1.7e308, 1.7e308, 3] }\n', 'grid."controller.k_a"',
         "finite"),
        ('[random]\nn = 2\n[random.uniform]\n"controller.k_a" = [-1.7e308, 1.7e308]\n',
         'random.uniform."controller.k_a"', "finite"),
        ("[random]\nn = 2\n[random.integers]\nseed = [0, 9223372036854775808]\n", "random.integers.seed",
         "64-bit"),
    ],
)  # fmt: skip
def test_values_the_sweep_cannot_expand_are_refused_cleanly(tmp_path, cli, body, key, expected):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning before the message
        r = cli("sweep", _sweep(tmp_path, body), "--out", tmp_path / "out")
    _refused(r, key, expected)


def test_values_of_two_types_that_are_equal_are_one_run():
    """1 and 1.0 for a float key are one scenario: a grid listing both is refused (as [1, 1] is),
    while values of a bool key and an integer key stay apart."""
    assert spec_mod._same_value(14) == spec_mod._same_value(14.0)
    assert spec_mod._same_value(True) != spec_mod._same_value(1)
    assert spec_mod._same_value([1, 2.0]) == spec_mod._same_value([1.0, 2])
    assert spec_mod._same_value("1") != spec_mod._same_value(1)


# ---------------------------------------------------------------------------------------- Ray


def test_ray_is_checked_before_anything_is_written(tmp_path, cli, monkeypatch):
    import importlib.util

    f = _sweep(tmp_path, "[grid]\nseed = [1, 2]\n")
    r = cli("sweep", f, "--out", tmp_path / "o", "--ray", "127.0.0.1:1")  # nothing listens on port 1
    _refused(r, "--ray", "cannot reach a Ray cluster at 127.0.0.1:1")
    _refused(cli("sweep", f, "--out", tmp_path / "o", "--ray", "no-port"), "--ray", "HOST:PORT")
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "ray" else real(n, *a))
    _refused(cli("sweep", f, "--out", tmp_path / "o", "--ray"), "--ray", "not installed", "pip install")
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------ outputs, disks


def test_an_empty_out_is_refused(tmp_path, cli):
    r = cli("sweep", _sweep(tmp_path, "[grid]\nseed = [1, 2]\n"), "--out", "", cwd=tmp_path)
    _refused(r, "--out", "empty")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def _enospc_after(monkeypatch, name: str, good: int) -> None:
    """os.write into `name` fails with ENOSPC after `good` writes (a disk that fills up)."""
    real = os.write
    n = {"writes": 0}

    def write(fd: int, data) -> int:
        if os.readlink(f"/proc/self/fd/{fd}").endswith(name):
            n["writes"] += 1
            if n["writes"] > good:
                raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")
def test_a_full_disk_names_the_file_and_keeps_the_table_of_what_finished(tmp_path, cli, monkeypatch):
    f = _sweep(tmp_path, "[grid]\nseed = [1, 2, 3]\n")
    out = tmp_path / "out"
    _enospc_after(monkeypatch, "runs.jsonl", good=1)
    r = cli("sweep", f, "--out", out, "--workers", "1")
    assert r.code == 1, r.err
    assert len(r.err_lines) == 1 and "runs.jsonl" in r.err_lines[0] and "No space" in r.err_lines[0], r.err
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert len(rows) == 1 and rows[0]["status"] == "timeout"  # the run that reached the log
    assert not list(out.glob("*.partial"))


def test_a_table_that_cannot_be_written_either_stays_as_it_was(tmp_path, cli, monkeypatch):
    f = _sweep(tmp_path, "[grid]\nseed = [1, 2]\n")
    out = tmp_path / "out"
    assert cli("sweep", f, "--out", out, "--workers", "1").code == 0
    before = (out / "results.parquet").read_bytes()
    g = _sweep(tmp_path, "[grid]\nseed = [1, 2, 3]\n", "g.toml")  # one more run: the table changes
    _enospc_after(monkeypatch, "runs.jsonl", good=0)
    import pyarrow.parquet

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pyarrow.parquet, "write_table", full)
    r = cli("sweep", g, "--out", out, "--workers", "1")
    assert r.code == 1 and len(r.err_lines) == 1, r.err
    assert "runs.jsonl" in r.err_lines[0] and "results.parquet kept as it was" in r.err_lines[0], r.err
    assert (out / "results.parquet").read_bytes() == before


def test_a_log_record_lacking_status_or_wall_time_does_not_block_a_resume(tmp_path, cli):
    f = _sweep(tmp_path, "[grid]\nseed = [1, 2]\n")
    out = tmp_path / "out"
    assert cli("sweep", f, "--out", out, "--workers", "1").code == 0
    recs = [json.loads(x) for x in (out / "runs.jsonl").read_text().splitlines()]
    del recs[0]["status"]
    del recs[1]["wall_s"]
    (out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    r = cli("sweep", f, "--out", out, "--workers", "1")
    assert r.code == 0, r.err
    assert "2 runs (2 run now, 0 found done)" in r.out  # both run again; no KeyError


def test_validation_shows_a_progress_line_on_a_terminal_and_the_error_stays_one_line(tmp_path):
    import fcntl
    import pty
    import struct
    import termios

    # 297 runs, the last of which has a seed past 2³² - 1: the sweep is validated run by run first
    f = _sweep(tmp_path, "[grid]\nseed = { range = [4294967000, 4294967297] }\n")
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    p = subprocess.run(
        [sys.executable, "-m", "uuvtransport.cli", "sweep", str(f), "--out", str(tmp_path / "o")],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, timeout=300,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 1 << 16)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    shown = seen.decode(errors="replace")
    assert p.returncode == 2, shown
    assert "validating" in shown  # the progress line, on the terminal
    last = shown.replace("\r", "\n").strip().splitlines()[-1]
    assert last.startswith("uuvtransport: error:") and "grid.seed" in last and "4294967296" in last, shown
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------- validate, render


def test_validate_checks_its_report_paths_before_running_any_case(tmp_path, cli, monkeypatch):
    from uuvtransport.validation import command as validate

    def never(*a, **k):
        raise AssertionError("a case ran before the report paths were checked")

    monkeypatch.setattr(validate, "run_cases", never)
    _refused(cli("validate", "--fast", "--json", ""), "--json", "empty")
    _refused(cli("validate", "--fast", "--md", tmp_path), "--md", "folder")
    f = tmp_path / "f"
    f.write_text("x")
    _refused(cli("validate", "--fast", "--json", f / "r.json"), "--json", "output file")


@pytest.mark.parametrize(
    ("flag", "value"), [("--width", "100000"), ("--width", "33"), ("--height", "8"), ("--height", "-2")]
)
def test_render_size_is_validated_before_anything_runs(tmp_path, cli, short_run, flag, value):
    log = short_run("single_lift", duration=1.0).mcap
    r = cli("render", log, "-o", tmp_path / "v.mp4", flag, value)
    _refused(r, flag, "even number of pixels")
    assert not list(tmp_path.iterdir())
