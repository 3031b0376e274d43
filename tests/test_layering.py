"""Data flows one way (architecture.md): each layer imports only the layers below it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "uuvtransport"
SIMULATOR = {"mujoco", "dm_control", "dm_env"}
LOG = {"mcap", "mcap_protobuf", "foxglove_schemas_protobuf", "foxglove", "rerun"}
# the subpackages that must stay plain numpy: the planner, formation, controllers and their kernels
PURE = ("kernels", "reference", "control", "guidance", "config", "sensing")
# which of the package's own layers each layer may import (a layer always may import itself)
ALLOWED = {
    "kernels": set(),
    "reference": set(),
    "config": {"paths", "fleet"},
    "control": {"kernels", "reference", "config", "fleet"},
    "guidance": {"kernels", "reference", "config", "control", "fleet", "errors"},
    "model": {"config", "paths", "kernels", "reference", "fleet"},
    # sensors, navigation filters, acoustic links and thrusters: plain numpy on the controllers' interface
    "sensing": {"config", "fleet", "kernels", "reference", "control"},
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
        "reference",
        "control",
        "guidance",
        "model",
        "io",
        "versions",
        "sensing",
    },
    # the Gymnasium and PettingZoo environments: on the simulation, with the dm_env environment's rewards
    "gym": {"config", "paths", "fleet", "errors", "kernels", "control", "guidance", "model", "sim", "env"},
    "viz": {
        "config",
        "paths",
        "fleet",
        "analysis",
        "errors",
        "signals",
        "reference",
        "kernels",
        "control",
        "guidance",
        "model",
        "io",
    },
}


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(third-party top-level modules, uuvtransport submodules) a file imports, at any depth."""
    tree = ast.parse(path.read_text())
    ext, own = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                (own if a.name.startswith("uuvtransport.") else ext).add(
                    a.name.removeprefix("uuvtransport.")
                    if a.name.startswith("uuvtransport.")
                    else a.name.split(".")[0]
                )
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "uuvtransport" or node.module.startswith("uuvtransport."):
                own.add(node.module.removeprefix("uuvtransport").lstrip("."))
            else:
                ext.add(node.module.split(".")[0])
    return ext, own


def _files(layer: str) -> list[Path]:
    files = sorted((PKG / layer).glob("*.py"))
    assert files, f"layer {layer}/ has no modules"
    return files


@pytest.mark.parametrize("layer", [p for p in PURE if (PKG / p).is_dir()])
def test_pure_layers_import_no_simulator_or_log(layer):
    for path in _files(layer):
        ext, _ = _imports(path)
        assert not (ext & (SIMULATOR | LOG)), f"{layer}/{path.name} imports {ext & (SIMULATOR | LOG)}"


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layers_import_only_layers_below(layer):
    if not (PKG / layer).is_dir():
        pytest.skip(f"{layer}/ does not exist yet")
    allowed = ALLOWED[layer]
    for path in _files(layer):
        _, own = _imports(path)
        for mod in own:
            if mod == "":  # `from uuvtransport import __version__`
                continue
            ok = (
                mod == layer
                or mod.startswith(layer + ".")
                or any(mod == a or mod.startswith(a + ".") for a in allowed)
            )
            assert ok, f"{layer}/{path.name} imports uuvtransport.{mod}, above its layer"


def test_only_the_io_layer_touches_mcap():
    for path in PKG.rglob("*.py"):
        if path.parent.name in ("io",):
            continue
        ext, _ = _imports(path)
        # foxglove: the SDK's WebSocket server (io/live.py) is the log's other transport
        assert not (ext & {"mcap", "mcap_protobuf", "foxglove"}), path.relative_to(PKG)


def test_public_api_resolves_and_planner_import_needs_no_mujoco():
    code = (
        "import sys, uuvtransport.guidance.iff, uuvtransport.control.adaptive_nn, "
        "uuvtransport.guidance.formation; "
        "assert 'mujoco' not in sys.modules and 'mcap' not in sys.modules; "
        "import uuvtransport as u; [getattr(u, n) for n in u.__all__]"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
