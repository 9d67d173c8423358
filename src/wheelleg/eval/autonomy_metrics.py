"""Metrics of the robot changing mode by itself (`autonomy.enabled`), from ground truth.

Columns used: `time_s`, `mode`, `robot_top_z_m` and the probes `tunnel{k}_entered_m`
(how far the robot's foremost point is past tunnel k's entrance, along its heading:
negative before it), `tunnel{k}_exited_m`; and the run's mode events, those the
autonomy asked for carrying `by: autonomy`.

A tunnel is *too low* when its clearance is under the true robot's lowest crawling
top (its lowest torso height plus half the torso's thickness, `crawl_kinematics.reach`):
the robot must stop before it. Before any other tunnel it must be *ready* (crawling or
kneeling, its highest point under the clearance) at least a distance before the mouth.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.control.events import Event
from wheelleg.control.types import Mode, Request
from wheelleg.eval.metrics import declares
from wheelleg.models.crawl_kinematics import reach
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.truth import true_params

AUTONOMY_REQUESTS = tuple(r.value for r in (Request.KNEEL, Request.KNEEL_TO_CRAWL,
                                             Request.CRAWL_TO_KNEEL, Request.STAND))
"""The requests the autonomy may make (the table of modes' way between balancing and
crawling, both ways)."""
READY_MODES = (Mode.CRAWL.value, Mode.KNEEL.value)
"""Modes in which the robot may come under a low ceiling."""


def too_low(scenario: Scenario) -> list[bool]:
    """For each tunnel, whether the true robot cannot crawl under it."""
    params = true_params(scenario)
    lowest_top = reach(params)[0] + params.geometry.torso_thickness / 2
    return [t.clearance_m < lowest_top for t in scenario.world.tunnels]


def _at(tel: dict[str, np.ndarray], t_s: float) -> int:
    return min(int(np.searchsorted(tel["time_s"], t_s)), len(tel["time_s"]) - 1)


def read_events(path: Path) -> list[Event]:
    """A run's events.jsonl, back as events."""
    with path.open(encoding="utf-8") as f:
        return [Event(**json.loads(line)) for line in f if line.strip()]


@declares("autonomous_switches", "ready_before_mouth_m", "stopped_before_m")
def autonomy_metrics(tel: dict[str, np.ndarray], scenario: Scenario,
                     events_path: Path) -> dict[str, Any]:
    """- `autonomous_switches`: each mode change the autonomy asked for: its time, from
      and to, and, from ground truth, how far the robot's foremost point then was before
      the mouth of the next tunnel it had not entered (`before_mouth_m`, that tunnel's
      index `tunnel`) and past the exit of the last tunnel it had left
      (`past_exit_m`, `exited_tunnel`), each None without such a tunnel;
    - `ready_before_mouth_m`: over the tunnels entered, the least distance before the
      mouth at which the robot had last become ready (None: none entered) [m];
    - `stopped_before_m`: over the tunnels too low, the least distance of the foremost
      point before the mouth over the run (None: no such tunnel) [m]; positive: never
      entered."""
    events = read_events(events_path)
    tunnels = scenario.world.tunnels
    entered = [tel[f"tunnel{k}_entered_m"] for k in range(len(tunnels))]
    exited = [tel[f"tunnel{k}_exited_m"] for k in range(len(tunnels))]
    switches = []
    for e in events:
        if e.kind != "mode" or e.data.get("by") != "autonomy":
            continue
        i = _at(tel, e.t_s)
        ahead = [(-float(x[i]), k) for k, x in enumerate(entered) if x[i] <= 0.0]
        left = [(float(x[i]), k) for k, x in enumerate(exited) if x[i] > 0.0]
        before, tunnel = min(ahead, default=(None, None))
        past, out = min(left, default=(None, None))
        switches.append({"t_s": e.t_s, "from": e.data["from"], "to": e.data["to"],
                         "before_mouth_m": before, "tunnel": tunnel,
                         "past_exit_m": past, "exited_tunnel": out})
    low = too_low(scenario)
    ready_mode = np.isin(tel["mode"], READY_MODES)
    ready_at = []
    for k, tunnel in enumerate(tunnels):
        inside = np.flatnonzero(entered[k] > 0.0)
        if low[k] or not inside.size:
            continue
        first = inside[0]
        ready = ready_mode[:first] & (tel["robot_top_z_m"][:first] < tunnel.clearance_m)
        unready = np.flatnonzero(~ready)
        since = unready[-1] + 1 if unready.size else 0
        ready_at.append(-float(entered[k][since]) if since < first else 0.0)
    stopped = [-float(entered[k].max()) for k in range(len(tunnels)) if low[k]]
    return {"autonomous_switches": switches,
            "ready_before_mouth_m": min(ready_at, default=None),
            "stopped_before_m": min(stopped, default=None)}
