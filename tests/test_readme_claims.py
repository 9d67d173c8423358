"""What the README and docs offer a user exists: the readers they name are installed, the
sensors they list as controller inputs are read by a controller, and every development
dependency is used by something (issue 15 item 9)."""

from __future__ import annotations

import importlib.util
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _text(paths: list[Path]) -> str:
    return "\n".join(p.read_text(encoding="utf-8") for p in paths)


def test_every_reader_the_docs_offer_is_installed():
    """`pandas.read_parquet(path)` and the like: a module whose reader the docs offer."""
    called = set(re.findall(r"`([a-z_][a-z0-9_]*)\.(?:[a-z_]+\.)*read_[a-z_]*\(", _text(DOCS)))
    missing = sorted(m for m in called - {"wheelleg"} if importlib.util.find_spec(m) is None)
    assert missing == []


def test_the_ankle_force_sensors_listed_as_an_input_are_read_by_a_controller():
    assert "ankle force sensors" in (ROOT / "README.md").read_text(encoding="utf-8")
    control = ROOT / "src" / "wheelleg" / "control"
    readers = [p.name for p in control.glob("*.py")
               if p.name != "types.py" and "observation.ankle_force_n" in p.read_text()]
    assert readers != []


def test_every_development_dependency_is_used():
    """Each `[dev]` package is imported by the tests, benchmarks or docs, or run by the
    Makefile (a pytest plugin: loaded there by its module, `-p xdist`)."""
    spec = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    dev = [re.split(r"[<>=\[ ]", d)[0] for d in spec["project"]["optional-dependencies"]["dev"]]
    code = _text([*(ROOT / "tests").glob("*.py"), *(ROOT / "benchmarks").glob("*.py"),
                  *(ROOT / "docs").glob("*.py")])
    make = (ROOT / "Makefile").read_text(encoding="utf-8")
    imports = set(re.findall(r"^\s*(?:import|from) ([a-z_][a-z0-9_]*)", code, re.M))
    plugins = set(re.findall(r"-p ([a-z_][a-z0-9_]*)", make))
    unused = [d for d in dev if d.replace("-", "_") not in imports
              and d.removeprefix("pytest-").replace("-", "_") not in plugins
              and not re.search(rf"\b{re.escape(d)}\b", make)]
    assert unused == []
