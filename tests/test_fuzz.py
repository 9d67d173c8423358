"""Fuzzing the scenario loader and `wheelleg run` with generated bad input: keys
deleted, unknown keys added, values replaced by wrong types, extreme numbers and
nested garbage, raw text. Every case ends in a valid scenario (or a run that
completes) or in a one-line error naming the file and a key; never in another
exception."""

from __future__ import annotations

import copy
import json
import math
import re
import tempfile
from pathlib import Path
from typing import Any
from unittest import mock

import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from wheelleg.cli import main
from wheelleg.scenarios import Scenario, ScenarioError, load_scenario
from wheelleg.scenarios.loader import scenario_yaml

FULL: dict[str, Any] = {
    "description": "every key",
    "duration_s": 12.0,
    "seed": 3,
    "world": {
        "ground": {"friction": 0.8},
        "tunnels": [{"start": {"x_m": 4.0, "y_m": 0.0, "yaw_deg": 0.0}, "clearance_m": 0.6,
                     "width_m": 0.8, "wall_thickness_m": 0.05,
                     "segments": [{"straight_m": 2.0}, {"arc_radius_m": 2.5, "angle_deg": 90.0}]}],
        "boxes": [{"pos_m": [2.0, 1.5, 0.1], "size_m": [0.2, 1.0, 0.2], "yaw_deg": 30.0}],
        "slopes": [{"start_x_m": -5.0, "length_m": 2.0, "width_m": 3.0, "angle_deg": 5.0}],
    },
    "robot": {
        "initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72, "x_m": 0.0,
                    "y_m": 0.0, "yaw_deg": 0.0, "pitch_deg": 0.0},
        "perturbation": {"mass_scale": 1.05, "com_offset_m": [0.01, 0.0, 0.0],
                         "link_length_scale": 1.0, "friction_scale": 0.9,
                         "torque_limit_scale": 0.9},
    },
    "sensors": {"model": "realistic", "latency_ms": 2, "command_latency_ms": 1,
                "gyro_bias_radps": [0.001, 0.0, 0.0], "noise_scale": 1.2},
    "operator": {
        "timeline": [{"t_s": 0.5, "v_mps": 0.5, "yaw_rate_radps": 0.0, "ramp_s": 1.0},
                     {"t_s": 2.0, "com_height_m": 0.6}, {"t_s": 4.0, "request": "kneel"},
                     {"t_s": 8.0, "torso_height_m": 0.35, "hip_roll_deg": 5.0}],
        "path": {"waypoints_m": [[3.0, 0.0], [6.0, 0.0]], "speed_mps": 0.3},
    },
    "disturbances": {"pushes": [{"t_s": 3.0, "body": "torso", "force_n": [60.0, 0.0, 0.0],
                                 "duration_s": 0.1, "point_m": [0.0, 0.0, 0.25]}]},
    "autonomy": {"enabled": False},
    "controllers": {"balance": {"accel_max_mps2": 1.2, "schedule_period": 5},
                    "lqr": {"theta": 100.0, "torque": 0.004}, "kneel": {"fall_s": 0.6},
                    "crawl": {"accel_mps2": 0.4}, "motion": {"margin_every": 50}},
    "expectations": [{"metric": "fell", "equals": False},
                     {"metric": "v_rmse_mps", "max": 0.05, "name": "speed tracking"},
                     {"metric": "drift_m", "min": 0.0, "max": 9.0}],
}
"""A valid scenario with every key: the seed the mutations start from."""

RUN: dict[str, Any] = {
    "description": "fuzzed short run",
    "duration_s": 0.02,
    "seed": 1,
    "world": {"ground": {"friction": 0.9},
              "boxes": [{"pos_m": [3.0, 0.0, 0.1], "size_m": [0.2, 0.2, 0.2]}],
              "tunnels": [{"start": {"x_m": 4.0}, "clearance_m": 0.6, "width_m": 0.8,
                           "segments": [{"straight_m": 1.0},
                                        {"arc_radius_m": 2.0, "angle_deg": 45.0}]}]},
    "robot": {"initial": {"mode": "balance", "pose": "stand", "pitch_deg": 0.5},
              "perturbation": {"mass_scale": 1.02, "friction_scale": 0.9}},
    "sensors": {"noise_scale": 1.5, "latency_ms": 1, "command_latency_ms": 2},
    "operator": {"timeline": [{"t_s": 0.0, "v_mps": 0.1}, {"t_s": 0.001, "request": "kneel"}]},
    "disturbances": {"pushes": [{"t_s": 0.0, "force_n": [10.0, 0.0, 0.0], "duration_s": 0.01}]},
    "expectations": [{"metric": "fell", "equals": False}, {"metric": "drift_m", "max": 1.0}],
}
"""A valid scenario that runs in tiny simulated time: the CLI mutations start here."""

STARTS = [("balance", "stand"), ("balance", "squat"), ("hold", "crawl"), ("crawl", "crawl"),
          ("kneel", "kneel"), ("passive", "stand"), ("hold", "kneel")]
"""Valid (mode, pose) pairs the CLI cases start from, so every controller is reached."""

FILE_LEVEL = re.compile(r"^(the top level must be a mapping|file is empty|malformed YAML|"
                        r"line \d+, column \d+: malformed YAML|cannot read file)")
"""Problems that concern the whole file, so name no key."""

MAX_RUN_S = 0.05
"""Simulated time of any valid CLI case [s]."""

# --- generated values ------------------------------------------------------------------

keys = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_-0123456789", min_size=1, max_size=10)
extreme = st.sampled_from([0, -1, 1, -0.0, 1e-300, -1e-300, 1e300, -1e300, 2**63, -(2**63),
                           10**40, math.inf, -math.inf, math.nan, True, False, None, "",
                           "1e-3", "nan", "∞", "0x10"]) | st.floats() | st.integers()
scalars = (st.none() | st.booleans() | st.integers() | st.floats()
           | st.text(max_size=12) | extreme)
garbage = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4)
                       | st.dictionaries(keys | st.integers(), inner, max_size=4),
                       max_leaves=8)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every place in a document: each dict value and list item, and the root."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return [*out, prefix]


def _get(doc: Any, path: tuple) -> Any:
    for part in path:
        doc = doc[part]
    return doc


OPS = ("number", "delete", "replace", "extreme", "unknown", "wrap")


@st.composite
def mutated(draw, base: dict[str, Any], frozen: tuple = (), ops: tuple = OPS) -> Any:
    """`base` after 1-3 mutations; paths under a key of `frozen` are left alone; a
    "number" mutation changes numbers only."""
    doc: Any = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        places = [p for p in _paths(doc) if not (p and p[0] in frozen)]
        if ops == ("number",):
            places = [p for p in places if isinstance(_get(doc, p), int | float)]
        # Uniform over the places: sampled_from would favour the first ones.
        path = draw(st.randoms(use_true_random=False)).choice(places)
        op = draw(st.sampled_from(ops))
        target = _get(doc, path)
        if op == "unknown" and isinstance(target, dict):
            target[draw(keys | st.integers())] = draw(garbage)
            continue
        if not path:  # the root is replaced, never deleted
            doc = draw(garbage)
            continue
        parent, last = _get(doc, path[:-1]), path[-1]
        if op == "number":  # often still valid: reaches the simulation with odd values
            parent[last] = draw(st.floats(-1e3, 1e3) | st.integers(-100, 100) | extreme)
        elif op == "delete":
            del parent[last]
        elif op == "extreme":
            parent[last] = draw(extreme)
        elif op == "wrap":
            parent[last] = draw(st.sampled_from([[target], {"value": target}, str(target)]))
        else:
            parent[last] = draw(garbage)
    return doc


def _dump(doc: Any) -> str:
    return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False)


def _check_message(message: str, label: str, doc: Any) -> None:
    """One line: '<label>: <key path>: <problem>', the key path starting at a key of
    the document or a required one; or '<label>: <problem>' for a whole-file problem."""
    assert "\n" not in message and "Traceback" not in message
    assert message.startswith(f"{label}: "), message
    rest = message[len(label) + 2:]
    if FILE_LEVEL.match(rest):
        return
    assert isinstance(doc, dict), message
    key_path, sep, problem = rest.partition(": ")
    assert sep and problem, message
    first = re.split(r"[.\[]", key_path)[0]
    assert first in {str(k) for k in doc} | set(Scenario.model_fields), message


def _load_or_error(text: str) -> tuple[Scenario | None, str]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_text(text, encoding="utf-8")
        try:
            return load_scenario(path), str(path)
        except ScenarioError as e:
            return None, str(e).replace(str(path), "fuzz.yaml")


def _check_round_trip(scenario: Scenario) -> None:
    # A campaign writes each trial's scenario as YAML: any valid one must load back equal.
    scenario_again, message = _load_or_error(scenario_yaml(scenario))
    assert scenario_again is not None, message
    assert scenario_again.model_dump(exclude={"name", "source"}) == scenario.model_dump(
        exclude={"name", "source"})


# --- the loader ------------------------------------------------------------------------


# Not too_slow either: on a host loaded by other jobs the generation of the mutated
# documents alone took 34 s for 8 inputs (2026-12-18), a measure of the host.
@settings(max_examples=400, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(mutated(FULL))
def test_loader_on_mutated_scenarios(doc):
    scenario, message = _load_or_error(_dump(doc))
    if scenario is None:
        _check_message(message, "fuzz.yaml", doc)
    else:
        _check_round_trip(scenario)


@settings(max_examples=100, deadline=None, database=None)
@given(keys | st.integers(), garbage)
def test_loader_names_an_unknown_key(where, value):
    doc = copy.deepcopy(FULL)
    doc["robot"]["perturbation"][where] = value
    scenario, message = _load_or_error(_dump(doc))
    assert scenario is None
    assert message.startswith(f"fuzz.yaml: robot.perturbation.{where}: unknown key"), message


@settings(max_examples=100, deadline=None, database=None)
@given(st.text(max_size=200) | st.sampled_from([
    "!!python/object/apply:os.system ['true']\n", "a: &x [*x]\n", "{a: 1, a: 2}\n",
    "description: x\nduration_s: 1\n\tseed: 2\n", "%YAML 9.9\n---\na: 1\n", "---\n...\n",
    "[" * 50, "description: x\nduration_s: !!binary aGVsbG8=\n"]))
def test_loader_on_raw_text(text):
    scenario, message = _load_or_error(text)
    if scenario is None:
        assert "\n" not in message and message.startswith("fuzz.yaml: "), message
    else:
        _check_round_trip(scenario)


def test_loader_on_bytes_that_are_not_utf8(tmp_path):
    path = tmp_path / "latin1.yaml"
    path.write_bytes("description: café\nduration_s: 1\n".encode("latin-1"))
    try:
        load_scenario(path)
    except ScenarioError as e:
        assert str(e).startswith(f"{path}: cannot read file (")
    else:
        raise AssertionError("a non-UTF-8 file loaded")


# --- the command line ------------------------------------------------------------------

BAD_DURATIONS = [0, -0.01, "soon", None, [0.01], {"s": 0.01}, math.inf, math.nan, "", "0.01s"]


@st.composite
def run_documents(draw) -> Any:
    base = copy.deepcopy(RUN)
    base["robot"]["initial"]["mode"], base["robot"]["initial"]["pose"] = draw(
        st.sampled_from(STARTS))
    # Half the cases change numbers only, so that many reach the simulation.
    rnd = draw(st.randoms(use_true_random=False))
    doc = draw(mutated(base, ("duration_s",), ("number",) if rnd.random() < 0.5 else OPS))
    if isinstance(doc, dict):  # whatever else changed, a valid case stays tiny
        bad = rnd.random() < 0.2
        doc["duration_s"] = draw(st.sampled_from(BAD_DURATIONS) if bad
                                 else st.floats(min_value=0.001, max_value=MAX_RUN_S))
    return doc


@settings(max_examples=200, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(run_documents())
def test_cli_run_on_mutated_scenarios(doc):
    with tempfile.TemporaryDirectory() as tmp:
        path, out = Path(tmp) / "fuzz.yaml", Path(tmp) / "run"
        path.write_text(_dump(doc), encoding="utf-8")
        with (mock.patch("sys.stderr") as stderr, mock.patch("sys.stdout")):
            code = main(["run", str(path), "--out", str(out), "--no-plots"])
        err = "".join(c.args[0] for c in stderr.write.call_args_list)
        event(f"exit {code}")  # shown by pytest --hypothesis-show-statistics
        if code == 2:
            assert err.startswith("wheelleg: ") and err.endswith("\n"), err
            _check_message(err[len("wheelleg: "):-1], str(path), doc)
            assert not out.exists()
            return
        assert code in (0, 1) and err == "", err
        metrics = json.loads((out / "metrics.json").read_text())
        assert "error" not in metrics, metrics.get("error")  # no exception inside the run
        assert metrics["completed"] and metrics["sim_time_s"] <= MAX_RUN_S + 1e-9
