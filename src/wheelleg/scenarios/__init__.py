"""Scenarios: validated, typed YAML descriptions of a simulated run."""

from wheelleg.scenarios.loader import (
    ScenarioError,
    builtin_descriptions,
    builtin_names,
    load_scenario,
)
from wheelleg.scenarios.schema import Expectation, Scenario

__all__ = [
    "Expectation",
    "Scenario",
    "ScenarioError",
    "builtin_descriptions",
    "builtin_names",
    "load_scenario",
]
