"""Metrics of a run through tunnels (paper, Experiment 5.2), from ground-truth telemetry.

Columns used: `time_s`, `contacts_tunnel`, `com_world_x_m`, `com_world_y_m` (the body
CoM), and the probes of `wheelleg.sim.probes`: `robot_top_z_m`, `tunnel{k}_entered_m`,
`tunnel{k}_exited_m`.

A tunnel is *under way* from the moment the robot's foremost point crosses its entrance
until its hindmost point has crossed the exit; the robot has *passed* it once the whole
robot is beyond the exit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wheelleg.eval.metrics import declares, episodes
from wheelleg.scenarios.geometry import polyline_distance, tunnel_polyline
from wheelleg.scenarios.schema import Scenario

INSIDE_TOL_M = 1e-6
"""A point projecting within this of the entrance or the exit is not inside [m]."""


def laterally_symmetric(scenario: Scenario) -> bool:
    """Nothing can move the robot off a straight centreline: straight tunnels, the robot
    starting on the first one's centreline along it, perfect sensors, no push, no
    fault, no sideways CoM offset. Then a lateral error is zero by symmetry (1e-13 of
    rounding), a number with no meaning."""
    tunnels = scenario.world.tunnels
    init, s = scenario.robot.initial, scenario.sensors
    straight = all(seg.arc_radius_m is None for t in tunnels for seg in t.segments)
    start = tunnels[0].start if tunnels else None
    on_line = start is not None and abs(init.yaw_deg - start.yaw_deg) < 1e-9 and abs(
        -np.sin(np.radians(start.yaw_deg)) * (init.x_m - start.x_m)
        + np.cos(np.radians(start.yaw_deg)) * (init.y_m - start.y_m)) < 1e-9
    quiet = s.model == "ideal" and not any(s.gyro_bias_radps or ())
    undisturbed = not scenario.disturbances.pushes and not scenario.disturbances.faults
    return (straight and on_line and quiet and undisturbed
            and scenario.robot.perturbation.com_offset_m[1] == 0.0)


@declares("passed", "tunnels_passed", "tunnel_contacts", "min_clearance_m",
          "lateral_error_max_m", "time_s")
def tunnel_metrics(tel: dict[str, np.ndarray], scenario: Scenario) -> dict[str, Any]:
    """`passed` (the whole robot beyond the exit of the last tunnel), `tunnels_passed`
    (how many tunnels the whole robot came out of after entering), `tunnel_contacts`
    (contact episodes of any robot geom with a tunnel, `episodes`), `min_clearance_m`
    (least gap between the robot's highest point and the ceiling of a tunnel under way
    [m]), `lateral_error_max_m` (largest distance of the body CoM from the centreline
    while the CoM is between entrance and exit [m]; None when `laterally_symmetric`),
    `time_s` (from the first entrance to the last exit [s]; None when not passed).
    NaN where a tunnel was never under way. For scenarios with tunnels."""
    tunnels = scenario.world.tunnels
    t = tel["time_s"]
    com = np.column_stack((tel["com_world_x_m"], tel["com_world_y_m"]))
    gaps, lateral, passed = [], [], 0
    for k, tunnel in enumerate(tunnels):
        came_in = np.flatnonzero(tel[f"tunnel{k}_entered_m"] > 0.0)
        passed += bool(came_in.size and (tel[f"tunnel{k}_exited_m"][came_in[0]:] > 0.0).any())
        under = (tel[f"tunnel{k}_entered_m"] > 0.0) & (tel[f"tunnel{k}_exited_m"] <= 0.0)
        if under.any():
            gaps.append(float((tunnel.clearance_m - tel["robot_top_z_m"][under]).min()))
        line = tunnel_polyline(tunnel)
        length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
        d, s = polyline_distance(line, com)
        # Off either end a point projects onto the end itself (up to rounding).
        inside = (s > INSIDE_TOL_M) & (s < length - INSIDE_TOL_M)
        if inside.any():
            lateral.append(float(np.abs(d[inside]).max()))
    entered = np.flatnonzero(tel["tunnel0_entered_m"] > 0.0)
    out = np.flatnonzero(tel[f"tunnel{len(tunnels) - 1}_exited_m"] > 0.0)
    out = out[out > entered[0]] if entered.size else out[:0]
    return {
        "passed": bool(out.size),
        "tunnels_passed": passed,
        "tunnel_contacts": episodes(tel["contacts_tunnel"] > 0, t),
        "min_clearance_m": min(gaps, default=float("nan")),
        "lateral_error_max_m": None if laterally_symmetric(scenario)
        else max(lateral, default=float("nan")),
        "time_s": float(t[out[0]] - t[entered[0]]) if out.size else None,
    }
