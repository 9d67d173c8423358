"""Layering rules that keep the controllers portable to a real robot and the layers
apart (README, "Layout"): each layer imports only the layers below it that it is
allowed to, and only the simulator's own layers import MuJoCo."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import wheelleg

PKG = Path(wheelleg.__file__).parent

BELOW: dict[str, set[str]] = {
    "robot": set(),
    "models": {"robot"},
    "control": {"robot", "models"},
    "interface": {"robot", "control"},
    "scenarios": {"robot", "models", "control"},
    "sim": {"robot", "models", "control", "interface", "scenarios"},
    "operator": {"robot", "control"},
    "planning": {"robot", "models", "control", "scenarios"},
    "loop": {"robot", "control", "interface"},
    "viz": {"robot", "models", "control", "interface", "scenarios", "sim", "loop"},
    "eval": {"robot", "models", "control", "interface", "scenarios", "sim", "operator",
             "planning", "loop", "viz"},
    "export": {"robot", "models", "control", "interface", "scenarios", "sim", "operator",
               "planning", "loop", "viz", "eval"},
    "envs": {"robot", "models", "control", "interface", "scenarios", "sim", "operator",
             "planning", "loop", "viz", "eval"},
    "cli": {"robot", "models", "control", "interface", "scenarios", "sim", "operator",
            "planning", "loop", "viz", "eval", "export"},
    "__main__": {"cli"},
}
"""The layers a layer may import (besides itself), bottom to top: the robot's
description; the paper's models; the controllers; the robot interface; the scenario
schema (it reads the controllers' tuning); the simulator, the operator and planning
from the scenario's map, side by side; the run loop (backend-agnostic: no simulator,
no scenario); figures; evaluation; files for other tools (the model folder, a run's
recording) and the Gymnasium environments, side by side; the command line, and
`python -m wheelleg`, which runs it."""
MUJOCO_LAYERS = {"sim", "export"}
"""The simulator and the files written for other tools (MJCF, a run's geometry)."""
MUJOCO_ALLOWED = {"robot/mjcf.py", "viz/video.py", "viz/viewer.py"}
"""Besides those layers: the model's MuJoCo spec, offscreen rendering and the live viewer."""


def _layer(path: Path) -> str:
    return path.relative_to(PKG).parts[0].removesuffix(".py")


def _imports(path: Path) -> set[str]:
    """Top-level modules and `wheelleg.<layer>` names imported by a file."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        modules = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                   [node.module] if isinstance(node, ast.ImportFrom) and node.module else [])
        for m in modules:
            parts = m.split(".")
            names.add(f"wheelleg.{parts[1]}" if parts[0] == "wheelleg" and len(parts) > 1
                      else parts[0])
    return names


def _files() -> list[Path]:
    return [f for f in sorted(PKG.rglob("*.py")) if f.name != "__init__.py" or
            f.parent != PKG]


def test_every_module_is_in_a_layer():
    assert {_layer(f) for f in _files()} == set(BELOW)


def test_each_layer_imports_only_the_layers_below_it_allowed():
    offenders = []
    for f in _files():
        layer = _layer(f)
        for name in _imports(f):
            if name.startswith("wheelleg."):
                other = name.removeprefix("wheelleg.")
                if other != layer and other not in BELOW[layer]:
                    offenders.append(f"{f.relative_to(PKG)} imports {name}")
    assert offenders == []


def test_only_the_simulator_imports_mujoco():
    offenders = [str(f.relative_to(PKG)) for f in _files()
                 if "mujoco" in _imports(f) and _layer(f) not in MUJOCO_LAYERS
                 and str(f.relative_to(PKG)) not in MUJOCO_ALLOWED]
    assert offenders == []


def test_controllers_load_without_the_simulator():
    """Importing every module of the layers the controllers, the run loop and the
    scenario schema are made of pulls in no simulator, even indirectly."""
    modules = [f"wheelleg.{'.'.join(f.relative_to(PKG).with_suffix('').parts)}"
               for f in _files() if _layer(f) in
               {"robot", "models", "control", "interface", "scenarios", "operator",
                "planning", "loop"} and f.name != "mjcf.py"]
    code = "import sys\n" + "".join(f"import {m}\n" for m in modules) + \
        "print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_evaluation_reads_the_simulator_through_its_truth_only():
    """`eval/` sees the simulator through `sim.truth` (the runner also builds the
    simulated robot on the chosen engine, and the campaign checks that engine), and what
    it computes from telemetry loads no simulator at all."""
    offenders = [f"{f.relative_to(PKG)} imports {m}" for f in _files() if _layer(f) == "eval"
                 for m in _sim_modules(f) if m != "wheelleg.sim.truth"
                 and not (f.relative_to(PKG).as_posix() in ("eval/runner.py",
                                                            "eval/campaign/run.py")
                          and m == "wheelleg.sim.engines")]
    assert offenders == []
    # The campaign package runs trials through the runner: it is the runner's side.
    modules = [f"wheelleg.eval.{f.stem}" for f in _files() if _layer(f) == "eval"
               and f.parent.name == "eval" and f.stem not in ("__init__", "runner")]
    code = "import sys\n" + "".join(f"import {m}\n" for m in modules) + \
        "print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _sim_modules(path: Path) -> set[str]:
    return {node.module for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, ast.ImportFrom) and node.module
            and node.module.startswith("wheelleg.sim")}
