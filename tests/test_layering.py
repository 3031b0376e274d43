"""Data flows one way: planner, formation and controllers are plain numpy (architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "uuvtransport"
PURE = [
    "planner.py",
    "formation.py",
    "controllers.py",
    "adaptive_nn.py",
    "_law_jit.py",
    "_flow_jit.py",
    "_measure_jit.py",
    "_metrics_jit.py",
    "_scale_jit.py",
    "plant.py",
    "guidance.py",
    "events.py",
]
FORBIDDEN = {"mujoco", "mcap", "mcap_protobuf", "rerun", "dm_control", "foxglove_schemas_protobuf"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("name", PURE)
def test_pure_modules_import_no_simulator_or_log(name):
    path = PKG / name
    if not path.exists():
        pytest.skip(f"{name} not in this build")
    assert not (_imports(path) & FORBIDDEN)


def test_only_the_log_module_touches_mcap():
    for path in PKG.glob("*.py"):
        if path.name != "log.py":
            assert not (_imports(path) & {"mcap", "mcap_protobuf"}), path.name


def test_public_api_resolves_and_planner_import_needs_no_mujoco():
    import subprocess
    import sys

    code = (
        "import sys, uuvtransport.planner, uuvtransport.adaptive_nn, uuvtransport.formation; "
        "assert 'mujoco' not in sys.modules and 'mcap' not in sys.modules; "
        "import uuvtransport as u; [getattr(u, n) for n in u.__all__]"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
