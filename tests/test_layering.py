"""Data flows one way (docs/architecture.md): each room imports only the rooms below it.

Every top-level module and package of `uuvtransport` is a room and is listed in `ROOMS` with the
rooms it may import; a room on disk that the table does not list fails, and so does a listed room
that is gone (a new room is added here with its floor, not skipped). The checks read the import
statements (`ast`, at any depth, inside functions too), so a lazy import counts like any other.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "uuvtransport"
SIMULATOR = {"mujoco", "dm_control", "dm_env"}
LOG = {"mcap", "mcap_protobuf", "foxglove_schemas_protobuf", "foxglove", "rerun"}
# the rooms that must stay plain numpy: the planner, formation, controllers, their kernels, the config
PURE = ("kernels", "reference", "control", "guidance", "config", "sensing")
# the rooms on the bottom floor: they import no other room
LEAVES = ("kernels", "reference", "paths", "fleet", "errors", "versions", "signals", "analysis")
# room -> the rooms it may import (a room always may import itself and `uuvtransport.__version__`)
ROOMS: dict[str, set[str]] = {
    **{leaf: set() for leaf in LEAVES},
    "config": {"paths", "fleet"},
    "control": {"kernels", "config", "fleet"},
    # guidance takes parts (sim/build.py makes them from a scenario): no config
    "guidance": {"kernels", "control", "fleet", "errors"},
    "model": {"config", "paths", "kernels", "fleet"},
    # sensors, navigation filters, acoustic links and thrusters: plain numpy on the controllers' interface
    "sensing": {"config", "fleet", "kernels", "control"},
    # io/wire.py compiles the log's encoder with numba itself (io may not import the kernels)
    "io": {"config", "model", "fleet", "errors", "signals"},
    "sim": {
        "config",
        "paths",
        "fleet",
        "analysis",
        "errors",
        "signals",
        "kernels",
        "control",
        "guidance",
        "model",
        "io",
        "versions",
        "sensing",
    },
    # `uuvtransport validate`: the physics against closed forms and other codes, above the simulation
    "validation": {"config", "paths", "fleet", "errors", "io", "model", "reference", "sim"},
    # the viewers read logs: never the simulation
    "viz": {
        "config",
        "paths",
        "fleet",
        "analysis",
        "errors",
        "signals",
        "kernels",
        "control",
        "guidance",
        "model",
        "io",
    },  # fmt: skip
    "env": {"config", "fleet", "control", "model", "sim"},
    # the Gymnasium and PettingZoo environments: on the simulation, with the dm_env environment's rewards
    "gym": {"config", "paths", "fleet", "errors", "kernels", "control", "guidance", "model", "sim", "env"},
    "sweep": {"config", "paths", "fleet", "errors", "signals", "io", "sim", "versions", "analysis"},
    "regression": {"config", "paths", "fleet", "errors", "signals", "io", "sim", "sweep"},
    "cli": {
        "config",
        "paths",
        "fleet",
        "errors",
        "signals",
        "kernels",
        "guidance",
        "model",
        "io",
        "sim",
        "validation",
        "viz",
        "sweep",
        "regression",
    },  # fmt: skip
}
# the old paths of moved modules, kept for one release: each may import only its new home
SHIMS = {
    "sim/validate.py": "validation",
    "sim/cable_cases.py": "validation",
    "sim/crosscheck.py": "validation",
    "sim/remus.py": "validation",
}


def _rooms_on_disk() -> set[str]:
    mods = {p.stem for p in PKG.glob("*.py") if p.name != "__init__.py"}
    pkgs = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    return mods | pkgs


def _files(room: str) -> list[Path]:
    if (PKG / f"{room}.py").exists():
        return [PKG / f"{room}.py"]
    return sorted((PKG / room).rglob("*.py"))


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(third-party top-level modules, uuvtransport submodules) a file imports, at any depth."""
    tree = ast.parse(path.read_text())
    ext, own = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("uuvtransport."):
                    own.add(a.name.removeprefix("uuvtransport."))
                else:
                    ext.add(a.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "uuvtransport" or node.module.startswith("uuvtransport."):
                own.add(node.module.removeprefix("uuvtransport").lstrip("."))
            else:
                ext.add(node.module.split(".")[0])
    return ext, own


def test_every_room_is_in_the_table_and_every_listed_room_exists():
    on_disk = _rooms_on_disk()
    assert on_disk - set(ROOMS) == set(), f"rooms with no floor in ROOMS: {sorted(on_disk - set(ROOMS))}"
    assert set(ROOMS) - on_disk == set(), f"rooms in ROOMS that are gone: {sorted(set(ROOMS) - on_disk)}"
    for room, allowed in ROOMS.items():
        assert allowed <= set(ROOMS), f"{room} may import an unknown room: {allowed - set(ROOMS)}"


def test_the_floors_have_no_circle():
    """The table itself is a ladder: no room may import, through others, a room that imports it."""
    seen: dict[str, set[str]] = {}

    def below(room: str, path: tuple[str, ...]) -> set[str]:
        assert room not in path, f"circle in ROOMS: {' -> '.join((*path, room))}"
        if room not in seen:
            seen[room] = set().union(*({r} | below(r, (*path, room)) for r in ROOMS[room]))
        return seen[room]

    for room in ROOMS:
        assert room not in below(room, ())


@pytest.mark.parametrize("room", PURE)
def test_pure_rooms_import_no_simulator_or_log(room):
    for path in _files(room):
        ext, _ = _imports(path)
        assert not (ext & (SIMULATOR | LOG)), f"{room}/{path.name} imports {ext & (SIMULATOR | LOG)}"


def test_the_kernels_import_only_numpy_numba_and_the_standard_library():
    for path in _files("kernels"):
        ext, _ = _imports(path)
        # llvmlite: numba's own code generator (kernels/exact.py asks it for the target's features)
        odd = {m for m in ext if m not in ("numpy", "numba", "llvmlite") and m not in sys.stdlib_module_names}
        assert not odd, f"kernels/{path.name} imports {odd}"


@pytest.mark.parametrize("room", sorted(ROOMS))
def test_rooms_import_only_rooms_below(room):
    allowed = ROOMS[room]
    for path in _files(room):
        _, own = _imports(path)
        rel = str(path.relative_to(PKG))
        shim = SHIMS.get(rel)
        if shim is not None:
            assert own and all(m == shim or m.startswith(shim + ".") for m in own), (rel, own)
            continue
        for mod in own:
            if mod == "":  # `from uuvtransport import __version__`
                continue
            top = mod.split(".")[0]
            assert top == room or top in allowed, f"{rel} imports uuvtransport.{mod}, above its floor"


def test_only_the_io_room_touches_mcap():
    for path in PKG.rglob("*.py"):
        if path.relative_to(PKG).parts[0] == "io":
            continue
        ext, _ = _imports(path)
        # foxglove: the SDK's WebSocket server (io/live.py) is the log's other transport
        assert not (ext & {"mcap", "mcap_protobuf", "foxglove"}), path.relative_to(PKG)


def test_public_api_resolves_and_planner_import_needs_no_mujoco():
    code = (
        "import sys, uuvtransport.guidance.iff, uuvtransport.control.adaptive_nn, "
        "uuvtransport.guidance.formation; "
        "assert 'mujoco' not in sys.modules and 'mcap' not in sys.modules; "
        "import uuvtransport as u; [getattr(u, n) for n in u.__all__]; "
        "assert set(u.__all__) == {'__version__', *u._EXPORTS}, 'TYPE_CHECKING names and _EXPORTS differ'"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
