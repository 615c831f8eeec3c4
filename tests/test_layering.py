"""The floors of ARCHITECTURE.md, read from the source: an import only ever points down.

vessel < sim < hal < autopilot < ground < apps < trials (and the other top-floor programs).
``sim`` is the plant alone and is reached from below the programs only through ``hal/sitl.py``.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROJECT = ("vessel", "sim", "hal", "autopilot", "ground", "apps", "trials", "sysid")
ALLOWED = {        # package -> project packages it may import (besides itself)
    "vessel": set(),
    "sim": {"vessel"},
    "hal": set(),                      # hal/sitl.py may import sim as well (below)
    "autopilot": {"hal", "vessel"},
    "ground": {"autopilot", "hal", "vessel"},
    "apps": {"ground", "autopilot", "hal", "sim", "vessel"},
    "trials": {"apps", "ground", "autopilot", "hal", "sim", "vessel"},
    "sysid": {"trials", "apps", "ground", "autopilot", "hal", "sim", "vessel"},
}
EXCEPTIONS = {("hal/sitl.py", "sim")}


def all_imports(path: Path) -> set[str]:
    """Top-level packages imported anywhere in ``path`` (lazy imports included)."""
    tree = ast.parse(path.read_text(), str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def project_imports(path: Path) -> set[str]:
    """The project packages among them."""
    return all_imports(path) & set(PROJECT)


def sources():
    for package in PROJECT:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield package, path


@pytest.mark.parametrize("package, path", list(sources()),
                         ids=lambda x: str(x.relative_to(ROOT)) if isinstance(x, Path) else x)
def test_imports_point_down(package, path):
    rel = str(path.relative_to(ROOT))
    upward = {name for name in project_imports(path) - {package} - ALLOWED[package]
              if (rel, name) not in EXCEPTIONS}
    assert not upward, f"{rel} imports {sorted(upward)}: above the {package} floor"


def test_the_rule_catches_an_upward_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from trials.scenarios import run\n    import apps.stack\n")
    assert project_imports(bad) == {"trials", "apps"}


def test_the_autopilot_speaks_no_mavlink():
    """Missions, fences and commands reach the autopilot as its own types (ground/ translates)."""
    offenders = [str(p.relative_to(ROOT)) for p in sorted((ROOT / "autopilot").rglob("*.py"))
                 if all_imports(p) & {"pymavlink", "ground"}]
    assert not offenders, f"MAVLink inside the autopilot: {offenders}"
