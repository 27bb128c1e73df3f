"""The package graph: protocol <- shared <- {haptic_pc, vr_pc}; simulation imports neither app.

Read from the source (every import statement, top level or inside a function),
and checked in a fresh interpreter for what ``import simulation`` loads.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: package -> top-level packages it must never import
FORBIDDEN = {
    "protocol": {"shared", "haptic_pc", "vr_pc", "simulation", "lockstep", "experiments"},
    "shared": {"haptic_pc", "vr_pc", "simulation", "lockstep", "experiments", "bench", "demo"},
    "simulation": {"haptic_pc", "vr_pc", "lockstep", "experiments", "bench", "demo"},
    "haptic_pc": {"vr_pc", "lockstep", "experiments", "bench", "demo"},
    "vr_pc": {"haptic_pc", "simulation", "lockstep", "experiments", "bench", "demo"},
    "lockstep": {"experiments", "bench", "demo"},
    "robot_pc": {"haptic_pc", "simulation", "lockstep", "experiments", "bench", "demo"},
}


def imported_packages(path: Path) -> set[str]:
    """Top-level names of every absolute import in ``path``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_only_what_the_graph_allows(package):
    files = sorted((REPO / package).rglob("*.py"))
    assert files, f"no sources under {package}/"
    bad = {
        str(f.relative_to(REPO)): sorted(imported_packages(f) & FORBIDDEN[package]) for f in files
    }
    assert {f: names for f, names in bad.items() if names} == {}


def test_import_simulation_loads_neither_app():
    out = subprocess.run(
        [sys.executable, "-c", "import sys, simulation; print('haptic_pc' in sys.modules, "
         "'vr_pc' in sys.modules, 'lockstep' in sys.modules, 'numpy' in sys.modules)"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    # numpy loaded proves the package really was imported (the physics needs it)
    assert out.stdout.split() == ["False", "False", "False", "True"]


def test_haptic_pc_imports_no_display_code():
    out = subprocess.run(
        [sys.executable, "-c", "import sys, haptic_pc, haptic_pc.cli, haptic_pc.simulated; "
         "print(sorted(m for m in sys.modules if m.split('.')[0] in "
         "('vr_pc', 'lockstep', 'experiments', 'bench', 'demo')))"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    assert out.stdout.strip() == "[]"
