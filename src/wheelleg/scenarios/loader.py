"""Loading scenario YAML files into validated `Scenario` objects.

Every way a file can be wrong ends in a `ScenarioError` whose message is one line,
"<file>: <key path>: <problem>", for the command line to print (exit status 2).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError
from pydantic_core import ErrorDetails

from wheelleg.scenarios.schema import KeyPathError, Scenario, show_value

BUILTIN_DIR = Path(__file__).parent / "builtin"
"""Where the built-in scenarios live, one `<name>.yaml` each."""

SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""libyaml's safe emitter where PyYAML was built with it, else PyYAML's own: the same
text (tests/test_campaign.py), in a quarter of the time (a campaign writes a scenario
file twice per trial: its own and the run's)."""

_LOADER_KEYS = ("name", "source")
"""Scenario fields the loader sets from the file; a YAML file may not set them."""


class ScenarioError(Exception):
    """A scenario that cannot be loaded; `str()` is one line naming the file, the key
    path (when there is one) and the problem."""

    def __init__(self, file: str, problem: str, key: str = "") -> None:
        self.file = file
        self.key = key
        self.problem = problem
        parts = [file, key, problem] if key else [file, problem]
        super().__init__(": ".join(" ".join(p.split()) for p in parts))


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.yaml"))


def builtin_descriptions() -> dict[str, str]:
    """Each built-in scenario's name and description; raises ScenarioError if one is bad."""
    return {name: load_scenario(name).description for name in builtin_names()}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Loads a built-in scenario by name (no `.yaml`/`.yml` suffix, no path separator)
    or a scenario file by path; raises ScenarioError."""
    name_or_path = str(name_or_path)
    is_name = not re.search(r"[/\\]|\.ya?ml$", name_or_path)
    if is_name:
        path = BUILTIN_DIR / f"{name_or_path}.yaml"
        if not path.is_file():
            raise ScenarioError(
                name_or_path, f"unknown scenario (built-ins: {', '.join(builtin_names())})"
            )
        label = path.name
    else:
        path = Path(name_or_path)
        label = name_or_path
    data = _read_yaml(path, label)
    for key in _LOADER_KEYS:
        if key in data:
            raise ScenarioError(label, "unknown key (it is set from the file name)", key)
    try:
        return Scenario.model_validate({**data, "name": path.stem, "source": str(path)})
    except ValidationError as e:
        errors = e.errors()
        key, problem = describe_error(errors[0])
        if len(errors) > 1:
            problem += f" (and {len(errors) - 1} more problem{'s' if len(errors) > 2 else ''})"
        raise ScenarioError(label, problem, key) from None


class UniqueKeyLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate keys, which it would silently overwrite."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _read_yaml(path: Path, label: str) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(label, "file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        reason = e.strerror if isinstance(e, OSError) else str(e)
        raise ScenarioError(label, f"cannot read file ({reason})") from None
    try:
        data = yaml.load(text, Loader=UniqueKeyLoader)  # a SafeLoader: plain data only
    except yaml.YAMLError as e:
        raise ScenarioError(label, *yaml_problem(e)) from None
    if data is None:
        raise ScenarioError(label, "file is empty (a scenario needs description and duration_s)")
    if not isinstance(data, dict):
        raise ScenarioError(
            label, f"the top level must be a mapping of keys, got {type(data).__name__}"
        )
    return data


def yaml_problem(e: yaml.YAMLError) -> tuple[str, str]:
    """(problem, location) of a YAML syntax error."""
    mark = getattr(e, "problem_mark", None)
    parts = [getattr(e, "context", None), getattr(e, "problem", None)]
    detail = ", ".join(p for p in parts if p) or str(e)
    if mark is None:
        return f"malformed YAML ({detail})", ""
    return f"malformed YAML ({detail})", f"line {mark.line + 1}, column {mark.column + 1}"


def _key_path(loc: tuple[str | int, ...]) -> str:
    """('world', 'tunnels', 0, 'clearance_m') -> 'world.tunnels[0].clearance_m'."""
    path = ""
    for part in loc:
        path += f"[{part}]" if isinstance(part, int) else (f".{part}" if path else part)
    return path


_TYPE_NAMES = {
    "float": "a valid number",
    "int": "an integer",
    "bool": "true or false",
    "string": "a string",
    "list": "a list",
    "tuple": "a list",
    "model": "a mapping",
}


def describe_error(error: ErrorDetails) -> tuple[str, str]:
    """(key path, problem) of one pydantic error, in short lower-case words."""
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx", {})
    got = show_value(error["input"])
    if kind == "value_error" and isinstance(ctx.get("error"), KeyPathError):
        problem: KeyPathError = ctx["error"]
        return _key_path(loc + problem.loc), problem.problem
    kind_root = re.sub(r"_(type|parsing|from_float)$", "", kind)
    if kind_root in _TYPE_NAMES and kind != kind_root:
        return _key_path(loc), f"input should be {_TYPE_NAMES[kind_root]}, got {got}"
    bounds = {
        "greater_than": ("must be greater than", "gt"),
        "greater_than_equal": ("must be at least", "ge"),
        "less_than": ("must be less than", "lt"),
        "less_than_equal": ("must be at most", "le"),
    }
    if kind in bounds:
        words, key = bounds[kind]
        return _key_path(loc), f"{words} {ctx[key]:g}, got {got}"
    if kind in ("too_short", "too_long"):
        words, n = (
            ("at least", ctx["min_length"])
            if kind == "too_short"
            else ("at most", ctx["max_length"])
        )
        items = "item" if n == 1 else "items"
        return _key_path(loc), f"must have {words} {n} {items}, got {ctx['actual_length']}"
    fixed = {
        "missing": "missing required key",
        "extra_forbidden": "unknown key",
        "finite_number": f"must be a finite number, got {got}",
        "literal_error": f"must be one of {ctx.get('expected')}, got {got}",
    }
    if kind in fixed:
        return _key_path(loc), fixed[kind]
    message = error["msg"]
    return _key_path(loc), message[:1].lower() + message[1:]


def scenario_yaml(scenario: Scenario) -> str:
    """The scenario as a YAML file the loader reads back to an equal scenario (name and
    source are not keys: they come from the file's name and path)."""
    data = scenario.model_dump(mode="json", exclude={"name", "source"}, exclude_none=True)
    # Flow style for the innermost lists and mappings; no line wrapping of descriptions.
    return yaml.dump(data, Dumper=SAFE_DUMPER, sort_keys=False, allow_unicode=True,
                     default_flow_style=None, width=10**6)
