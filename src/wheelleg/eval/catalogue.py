"""Which metrics a scenario's run reports, known before the run.

Each metrics function declares the names it returns (`eval.metrics.declares`); this
table says when each applies, from the scenario's content alone. From it a scenario's
metric names are known when it loads, so that an expectation on a metric the run will
not produce is refused then, with a suggestion, instead of failing after the run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.eval.autonomy_metrics import AUTONOMY_REQUESTS, autonomy_metrics
from wheelleg.eval.balance_metrics import (
    commands,
    height_metrics,
    push_metrics,
    tracking_metrics,
)
from wheelleg.eval.drive_metrics import drive_metrics
from wheelleg.eval.kneel_metrics import kneel_metrics, motion_metrics
from wheelleg.eval.metrics import generic_metrics
from wheelleg.eval.pose_metrics import path_metrics, pose_metrics
from wheelleg.eval.standup_metrics import standup_metrics
from wheelleg.eval.tunnel_metrics import tunnel_metrics
from wheelleg.planning.crawl_path import crawl_path
from wheelleg.scenarios.loader import ScenarioError
from wheelleg.scenarios.schema import Scenario

RUN_METRICS = ("scenario", "seed", "engine", "completed", "success", "sim_time_s", "wall_time_s",
               "realtime_factor", "control_cycle_us", "expectations")
"""What the runner itself writes into every metrics.json."""


@dataclass(frozen=True)
class MetricGroup:
    """Metrics computed together, and when a scenario calls for them."""

    compute: Callable[..., dict[str, Any]]
    """(telemetry, scenario) -> {name: value}, declaring its names (`declares`); with
    `reads_events`, (telemetry, scenario, events path)."""
    applies: Callable[[Scenario], bool]
    """Whether the scenario calls for them."""
    reads_events: bool = False
    """The metrics also read the run's event log (events.jsonl)."""

    @property
    def names(self) -> tuple[str, ...]:
        return self.compute.names


MOTION_REQUESTS = {"crawl_to_kneel", "kneel_to_crawl", "stand"}
"""Requests that may play the motion library (`stand` from crawling kneels first)."""


def requests_of(scenario: Scenario) -> set[str]:
    """The requests a run of `scenario` may make: its timeline's, and with the autonomy
    on, those the autonomy may ask for itself."""
    timeline = {e.request for e in scenario.operator.timeline}
    return timeline | set(AUTONOMY_REQUESTS) if scenario.autonomy.enabled else timeline


GROUPS = (
    MetricGroup(tracking_metrics,
                lambda s: commands(s, "v_mps") or commands(s, "yaw_rate_radps")),
    MetricGroup(height_metrics,
                lambda s: any(e.com_height_m is not None for e in s.operator.timeline)),
    MetricGroup(push_metrics, lambda s: bool(s.disturbances.pushes)),
    MetricGroup(tunnel_metrics, lambda s: bool(s.world.tunnels)),
    MetricGroup(pose_metrics, lambda s: True),
    MetricGroup(path_metrics, lambda s: crawl_path(s) is not None),
    MetricGroup(kneel_metrics, lambda s: "kneel" in requests_of(s)),
    MetricGroup(motion_metrics, lambda s: bool(requests_of(s) & MOTION_REQUESTS)),
    MetricGroup(standup_metrics, lambda s: "stand" in requests_of(s), reads_events=True),
    MetricGroup(autonomy_metrics, lambda s: s.autonomy.enabled, reads_events=True),
)
"""The scenario-specific metrics; `generic_metrics` and `drive_metrics` are in every run."""


def metric_names(scenario: Scenario) -> tuple[str, ...]:
    """Every metric a run of `scenario` reports."""
    names = [*RUN_METRICS, *generic_metrics.names, *drive_metrics.names]
    for group in GROUPS:
        if group.applies(scenario):
            names += group.names
    return tuple(dict.fromkeys(names))


def scenario_metrics(tel: dict[str, np.ndarray], scenario: Scenario,
                     events_path: Path) -> dict[str, Any]:
    """The scenario-specific metrics of a run (`GROUPS`), `events_path` its event log."""
    out: dict[str, Any] = {}
    for group in GROUPS:
        if group.applies(scenario):
            extra = (events_path,) if group.reads_events else ()
            values = group.compute(tel, scenario, *extra)
            if set(values) != set(group.names):  # a function and its declaration disagree
                raise AssertionError(f"{group.compute.__name__} returned {sorted(values)}, "
                                     f"declared {sorted(group.names)}")
            out.update(values)
    return out


def check_expectations(scenario: Scenario) -> None:
    """Raise `ScenarioError` for the first expectation on a metric the scenario's run
    will not report, naming the closest one that it does."""
    names = metric_names(scenario)
    for k, e in enumerate(scenario.expectations):
        if e.metric in names:
            continue
        close = get_close_matches(e.metric, names, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ScenarioError(scenario.source or scenario.name,
                            f"{e.metric!r} is not a metric of this scenario{hint}",
                            f"expectations[{k}].metric")
