"""Every command writes through one safe writer (`uuvtransport.io.safe`): a symbolic link planted at
any temporary, final name, lock, log or subfolder of any command never leads a write outside the
output folder.

Why the check is independent of the code under test: it reads the file system's own state. A victim
folder outside the output holds files and a folder that every planted link points at (or, for a
dangling link, a name that a followed write would create); it is snapshotted with `lstat` (type,
bytes, mode; links never followed) before and after each command, and must not change. The names
planted are those the writers used before (`.NAME.tmp`, `.NAME.<pid>.partial`, `.STEM.partial.mp4`),
the final names the commands document, and the very temporary name each writer tries first
(`io.safe._temp_name` is patched to give a known name on a writer's first attempt).
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from uuvtransport.io import safe
from uuvtransport.io.log import read_run

PLANTED = "planted"  # the token of every writer's first temporary name in these tests
COUNTS = {"links": 0, "commands": 0}  # what was planted and tried (printed by the last test)


def _first_try(orig: Callable[[str, int], str]) -> Callable[[str, int], str]:
    def name(n: str, attempt: int) -> str:
        return f".{n}.{PLANTED}.partial" if attempt == 0 else orig(n, attempt)

    return name


def _tmp(name: str) -> str:
    """The temporary a writer of NAME tries first here."""
    return f".{name}.{PLANTED}.partial"


def snapshot(root: Path) -> dict[str, tuple]:
    """Every entry below root: (type, bytes or link target, mode), read without following a link."""
    out: dict[str, tuple] = {}
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        for n in dirnames + filenames:
            p = Path(dirpath) / n
            st = p.lstat()
            if stat.S_ISLNK(st.st_mode):
                out[str(p.relative_to(root))] = ("link", os.readlink(p), st.st_mode)
            elif stat.S_ISDIR(st.st_mode):
                out[str(p.relative_to(root))] = ("dir", None, st.st_mode)
            else:
                out[str(p.relative_to(root))] = ("file", p.read_bytes(), st.st_mode, st.st_mtime_ns)
    return out


@dataclass
class World:
    tmp: Path
    out: Path  # everything a command writes lies below this
    victim: Path
    links: list[tuple[Path, str, bool]] = field(default_factory=list)  # (where, kind, final name)

    def plant(self, rel: str, kind: str, final: bool = False) -> None:
        """A link at out/rel: "file" to a victim file, "new" dangling into the victim folder (a
        followed write would create it), "dir" to a victim folder."""
        where = self.out / rel
        where.parent.mkdir(parents=True, exist_ok=True)
        n = len(self.links)
        target = {
            "file": self.victim / "precious.txt",
            "new": self.victim / f"new_{n}",
            "dir": self.victim / "vault",
        }[kind]
        where.symlink_to(target)
        self.links.append((where, kind, final))


@pytest.fixture
def world(tmp_path, monkeypatch) -> World:
    victim = tmp_path / "victim"
    (victim / "vault").mkdir(parents=True)
    (victim / "precious.txt").write_text("precious\n")
    (victim / "vault" / "inside.txt").write_text("also precious\n")
    (victim / "run.mcap").write_text("an unrelated file\n")
    monkeypatch.setattr(safe, "_temp_name", _first_try(safe._temp_name))
    out = tmp_path / "out"
    out.mkdir()
    return World(tmp_path, out, victim)


def _check(world: World, before: dict, r, refused: bool) -> None:
    COUNTS["links"] += len(world.links)
    COUNTS["commands"] += 1
    assert snapshot(world.victim) == before, "a write went through a planted link"
    assert "Traceback" not in r.err, r.err
    if refused:
        assert r.code == 2, (r.code, r.err)
        assert len(r.err_lines) == 1 and "symbolic link" in r.err_lines[0], r.err
        return
    assert r.code in (0, 1), (r.code, r.err)  # 1: a regression figure may leave its bound; not a write
    for where, _, final in world.links:
        if final:  # the command's own file replaced the link (rename), never followed it
            assert where.is_file() and not where.is_symlink(), where
        else:
            assert where.is_symlink(), f"{where}: a planted link was removed or replaced"
    leftovers = [p for p in world.out.rglob("*.partial") if not p.is_symlink()]
    assert not leftovers, leftovers


@pytest.fixture(scope="module")
def log(short_run) -> Path:
    return short_run("single_lift", duration=2.0).mcap


def _tiny_scenario(tmp: Path) -> Path:
    p = tmp / "tiny.toml"
    p.write_text('name = "tiny"\nseed = 3\nduration_s = 0.4\n[planner]\ngoal_m = [60.0, 60.0, 20.0]\n')
    return p


# ------------------------------------------------------------------------------------- run


def test_run_and_its_video_never_follow_a_link(world, cli):
    for name, kind in (("run.mcap", "file"), ("summary.json", "new"), ("run.mp4", "file")):
        world.plant(f"r/{name}", kind, final=True)
        world.plant(f"r/{_tmp(name)}", "dir" if name == "run.mp4" else kind)
    for old in (".run.mcap.partial", ".summary.json.tmp", ".run.partial.mp4"):
        world.plant(f"r/{old}", "file")
    before = snapshot(world.victim)
    r = cli("run", _tiny_scenario(world.tmp), "--video", "--out", world.out / "r")
    _check(world, before, r, refused=False)
    assert read_run(world.out / "r" / "run.mcap").t.size > 0


@pytest.mark.parametrize("rel", ["r", "r/.lock"])
def test_run_refuses_a_linked_folder_or_lock(world, cli, rel):
    if rel == "r/.lock":
        (world.out / "r").mkdir()
    world.plant(rel, "dir" if rel == "r" else "new")
    before = snapshot(world.victim)
    r = cli("run", _tiny_scenario(world.tmp), "--out", world.out / "r")
    _check(world, before, r, refused=True)


# ------------------------------------------------------------------ files named by -o / --save


def test_export_model_plan_replay_render_never_follow_a_link(world, cli, log):
    sc = _tiny_scenario(world.tmp)
    pid = os.getpid()
    cases = [
        (["export-model", sc, "-o", world.out / "scene.xml"], "scene.xml", [".scene.xml.tmp"]),
        (["plan", sc, "-o", world.out / "plan.png"], "plan.png", []),
        (["replay", log, "--save", world.out / "run.rrd"], "run.rrd", [f".run.rrd.{pid}.partial"]),
        (
            ["render", log, "-o", world.out / "v.mp4", "--width", "64", "--height", "48", "--fps", "4"],
            "v.mp4",
            [".v.partial.mp4"],
        ),
    ]
    for i, (_, name, olds) in enumerate(cases):
        world.plant(name, "new" if i % 2 else "file", final=True)
        # a writer that opens a path (Rerun, ffmpeg) gets a new private folder: plant a link there
        world.plant(_tmp(name), "dir" if name in ("run.rrd", "v.mp4") else "file")
        for old in olds:
            world.plant(old, "file")
    before = snapshot(world.victim)
    for argv, _, _ in cases:
        r = cli(*argv)
        assert r.code == 0, r.err
        COUNTS["commands"] += 1
    COUNTS["commands"] -= 1  # _check counts the last one
    _check(world, before, r, refused=False)


# -------------------------------------------------------------------------------------- plot


def test_plot_never_follows_a_link(world, cli, log):
    from uuvtransport.viz.plot import available_figures

    have = available_figures(read_run(log))
    for i, stem in enumerate(have):
        world.plant(f"figs/{stem}.png", "new" if i % 2 else "file", final=have[stem] is None)
        world.plant(f"figs/{_tmp(stem + '.png')}", "file")
    before = snapshot(world.victim)
    r = cli("plot", log, "-o", world.out / "figs")
    _check(world, before, r, refused=False)


def test_plot_refuses_a_linked_folder(world, cli, log):
    world.plant("figs", "dir")
    before = snapshot(world.victim)
    _check(world, before, cli("plot", log, "-o", world.out / "figs"), refused=True)


# -------------------------------------------------------------------------------- regression


def _cases(world: World, monkeypatch) -> Path:
    from uuvtransport.regression import suite

    cases = world.out / "cases"
    cases.mkdir(exist_ok=True)
    (cases / "tiny.toml").write_text(_tiny_scenario(world.tmp).read_text())
    monkeypatch.setattr(suite, "cases_dir", lambda: cases)
    return cases


def test_regression_json_bounds_and_runs_never_follow_a_link(world, cli, monkeypatch):
    _cases(world, monkeypatch)
    world.plant("r.json", "file", final=True)
    world.plant(".r.json.tmp", "file")
    world.plant(_tmp("r.json"), "new")
    # a dangling link at the bounds file: read as missing, replaced by the new bounds
    world.plant("cases/tiny.bounds.toml", "new", final=True)
    world.plant("cases/.tiny.bounds.toml.tmp", "file")
    world.plant(f"cases/{_tmp('tiny.bounds.toml')}", "file")
    world.plant("runs/tiny/run.mcap", "file", final=True)
    world.plant("runs/tiny/summary.json", "new", final=True)
    world.plant(f"runs/tiny/{_tmp('run.mcap')}", "file")
    before = snapshot(world.victim)
    r = cli(
        "regression", "--update-bounds", "--json", world.out / "r.json", "--out", world.out / "runs",
        "-j", "1", "tiny",
    )  # fmt: skip
    _check(world, before, r, refused=False)


@pytest.mark.parametrize("rel", ["runs", "runs/tiny"])
def test_regression_refuses_a_linked_run_folder(world, cli, monkeypatch, rel):
    _cases(world, monkeypatch)
    if rel == "runs/tiny":
        (world.out / "runs").mkdir()
    world.plant(rel, "dir")
    before = snapshot(world.victim)
    r = cli("regression", "--json", world.out / "r.json", "--out", world.out / "runs", "-j", "1", "tiny")
    _check(world, before, r, refused=True)


# ---------------------------------------------------------------------------------- validate


def test_validate_reports_never_follow_a_link(world, cli, monkeypatch):
    from uuvtransport.validation import command as validate
    from uuvtransport.validation.table import Case

    # the writing is under test, not the physics (tests/test_validate.py): two real rows, at once
    rows = [Case("c", "q", 1.0, 1.0, 0.0, 0.01, 0.001, True)] * 2
    terms = {"hull": [0.0] * 6, "payload": [0.0] * 6}
    monkeypatch.setattr(validate, "run_cases", lambda fast=False: (rows, terms))
    world.plant("v.json", "new", final=True)
    world.plant("v.md", "file", final=True)
    world.plant(_tmp("v.json"), "file")
    world.plant(_tmp("v.md"), "new")
    before = snapshot(world.victim)
    r = cli("validate", "--fast", "--json", world.out / "v.json", "--md", world.out / "v.md")
    _check(world, before, r, refused=False)


# ------------------------------------------------------------------------------------- sweep


def _sweep_file(world: World) -> tuple[Path, list[str]]:
    from uuvtransport.sweep.spec import load_sweep

    f = world.tmp / "s.toml"
    base = _tiny_scenario(world.tmp)
    f.write_text(f'base = "{base}"\n[overrides]\nduration_s = 0.3\n[grid]\nseed = [1, 2]\n')
    return f, [r.run_id for r in load_sweep(f).runs]


def test_sweep_never_follows_a_link(world, cli):
    f, ids = _sweep_file(world)
    pid = os.getpid()
    for i, name in enumerate(("sweep.json", "results.parquet", "summary.png")):
        world.plant(f"sw/{name}", "new" if i % 2 else "file", final=True)
        world.plant(f"sw/{_tmp(name)}", "file")
        world.plant(f"sw/.{name}.{pid}.partial", "file")
    for rid in ids:
        world.plant(f"sw/runs/{rid}/run.mcap", "file", final=True)
        world.plant(f"sw/runs/{rid}/summary.json", "new", final=True)
        world.plant(f"sw/runs/{rid}/{_tmp('run.mcap')}", "file")
        world.plant(f"sw/runs/{rid}/{_tmp('summary.json')}", "new")
    before = snapshot(world.victim)
    r = cli("sweep", f, "--out", world.out / "sw", "--workers", "1", "--mcap")
    _check(world, before, r, refused=False)
    assert "2 runs (2 run now" in r.out, r.out


@pytest.mark.parametrize("rel", ["sw", "sw/.sweep.lock", "sw/runs.jsonl", "sw/runs", "sw/runs/RID"])
def test_sweep_refuses_a_linked_folder_lock_log_or_run_folder(world, cli, rel):
    f, ids = _sweep_file(world)
    rel = rel.replace("RID", ids[1])
    world.plant(rel, "dir" if rel.count("/") != 1 or rel.endswith("runs") else "file")
    before = snapshot(world.victim)
    r = cli("sweep", f, "--out", world.out / "sw", "--workers", "1", "--mcap")
    _check(world, before, r, refused=True)
    assert not (world.out / "sw" / "results.parquet").exists()


# ----------------------------------------------------------------------------- the writer itself


def test_a_planted_temporary_is_skipped_and_a_taken_folder_gives_up(tmp_path, monkeypatch):
    folder = safe.OutFolder(tmp_path / "o")
    (folder.path / ".x.bin.planted.partial").symlink_to(tmp_path / "elsewhere")
    monkeypatch.setattr(safe, "_temp_name", _first_try(safe._temp_name))
    folder.write_bytes("x.bin", b"data")
    assert (folder.path / "x.bin").read_bytes() == b"data" and not (tmp_path / "elsewhere").exists()
    monkeypatch.setattr(safe, "_temp_name", lambda n, a: f".{n}.{PLANTED}.partial")
    with pytest.raises(safe.OutputError, match="names taken"):
        folder.write_bytes("x.bin", b"more")
    assert (folder.path / "x.bin").read_bytes() == b"data"
    folder.close()


def test_an_append_or_lock_refuses_a_fifo_and_a_failed_write_keeps_the_old_file(tmp_path):
    folder = safe.OutFolder(tmp_path)
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(safe.OutputError, match="regular file"):
        folder.open_append("pipe")  # O_NONBLOCK: refused at once, never blocks
    with pytest.raises(safe.OutputError, match="regular file"):
        folder.lock("pipe", "busy")
    folder.write_text("keep.txt", "old\n")
    with pytest.raises(RuntimeError), folder.atomic("keep.txt") as f:
        f.write(b"half a ")
        raise RuntimeError("the writer failed")
    assert (tmp_path / "keep.txt").read_text() == "old\n"
    assert not list(tmp_path.glob("*.partial"))
    folder.close()


def test_zz_counts():
    """What the tests above planted and tried (run with -s to see the line; the report quotes it)."""
    print(f"\nsymlink test: {COUNTS['links']} links planted over {COUNTS['commands']} command runs")
