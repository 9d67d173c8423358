"""Layering rules that keep the controllers portable to a real robot."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import wheelleg

PKG = Path(wheelleg.__file__).parent


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_control_and_models_never_import_mujoco():
    files = sorted((PKG / "control").rglob("*.py")) + sorted((PKG / "models").rglob("*.py"))
    assert files
    offenders = [str(f.relative_to(PKG)) for f in files if "mujoco" in _imports(f)]
    assert offenders == []


def test_controllers_load_without_the_simulator():
    """Importing every control and model module pulls in no simulator, even indirectly."""
    modules = [f"wheelleg.{p.parent.name}.{p.stem}" for d in ("control", "models")
               for p in sorted((PKG / d).glob("*.py")) if p.stem != "__init__"]
    code = "import sys\n" + "".join(f"import {m}\n" for m in modules) + \
        "print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
