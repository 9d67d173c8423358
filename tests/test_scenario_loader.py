"""The scenario loader: every bad input is one line naming the file, the key path and
the problem; valid files load with their values and the defaults filled in."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
import yaml
from pydantic import BaseModel

from wheelleg.scenarios import (
    Expectation,
    Scenario,
    ScenarioError,
    builtin_descriptions,
    builtin_names,
    load_scenario,
)
from wheelleg.scenarios.schema import ROBOT_BODIES

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"

MINIMAL = {"description": "minimal", "duration_s": 5.0}
TUNNEL = {"clearance_m": 0.6, "width_m": 0.8, "segments": [{"straight_m": 2.0}]}

FULL = """\
description: "every key"
duration_s: 12.5
seed: 3
world:
  ground: {friction: 0.8}
  tunnels:
    - start: {x_m: 1.0, y_m: -0.5, yaw_deg: 10.0}
      clearance_m: 0.6
      width_m: 0.8
      wall_thickness_m: 0.1
      segments:
        - {straight_m: 2.0}
        - {arc_radius_m: 2.5, angle_deg: -90.0}
  boxes:
    - {pos_m: [3.0, 0.0, 0.1], size_m: [0.2, 1.0, 0.2], yaw_deg: 15.0}
  slopes:
    - {start_x_m: 3.0, length_m: 2.0, width_m: 3.0, angle_deg: -5.0}
robot:
  initial:
    mode: balance
    pose: squat
    com_height_m: 0.5
    x_m: 0.1
    y_m: 0.2
    yaw_deg: 45.0
    pitch_deg: 1.5
  perturbation:
    mass_scale: 1.1
    com_offset_m: [0.01, 0.02, 0.03]
    link_length_scale: 0.95
    friction_scale: 0.0
    torque_limit_scale: 0.8
sensors:
  model: realistic
  latency_ms: 50
  command_latency_ms: 10
  gyro_bias_radps: [0.1, 0.2, 0.03]
  noise_scale: 2.0
  rangefinders:
    - {part: urg_04lx, body: torso, boresight_deg: 30.0, pos_m: [0.06, 0.0, 0.79]}
operator:
  timeline:
    - {t_s: 0.5, v_mps: 1.0, yaw_rate_radps: 0.1, com_height_m: 0.72, ramp_s: 0.5}
    - {t_s: 0.5, torso_height_m: 0.35, hip_roll_deg: -3.0, request: kneel_to_crawl}
  path:
    waypoints_m: [[0, 0], [2, 0], [2, 1.5]]
    speed_mps: 0.3
disturbances:
  pushes:
    - {t_s: 2.0, body: left_forearm, force_n: [80.0, 0.0, -1.0], duration_s: 0.1,
       point_m: [0.0, 0.0, 0.25]}
  faults:
    - {kind: encoder_spike, t_s: 1.0, duration_s: 0.5, joint: left_knee, offset_deg: 2.0,
       spike_rate_hz: 10.0}
    - {kind: joint_weak, t_s: 1.0, duration_s: 1.0, joint: right_knee, torque_scale: 0.5}
autonomy:
  enabled: false
controllers:
  balance:
    schedule_period: 5
    accel_max_mps2: 1.5
    smoothing_s: 0.12
    yaw_accel_max_radps2: 3
    height_rate_mps: 0.06
    wheel_error_max_rad: 2.5
    fall_theta_rad: 0.6
    h_min_m: 0.34
    h_max_m: 0.73
    stance_max_m: 0.735
    h_step_m: 0.0025
    start_blend_s: 1
    sway_pitch_rad: 0.003
    sway_fade_s: 1
    identify_s: 5
    scissor_corner_hz: 1
  lqr:
    theta: 100
    wheel_angle: 0.111111
    theta_rate: 1
    wheel_rate: 0.0625
    torque: 0.00390625
    heading: 4
    heading_rate: 1.5625
    scissor_rate: 1
  com_height:
    sway_hz: 3.5
    band_ratio: 1.5
    memory_s: 6
    moving_memory_s: 1.5
    rolling_radius_m: 0.12665
    min_pitch_rms_rad: 0.0005
    residual_max_m: 0.0003
    hold_s: 2
    warmup_s: 1
    offset_max_m: 0.03
    prior_s: 0.5
    mass_tau_s: 1
  kneel:
    lower_com_height_m: 0.36
    still_speed_mps: 0.02
    still_rate_radps: 0.02
    retry_wait_s: 1
    retry_speed_mps: 0.05
    retry_rate_radps: 0.05
    tip_angle_rad: 0.15
    tip_s: 0.25
    fall_s: 0.5
    fold_lead: 0.15
    fold_catchup: 1.3
    go_capture_m: 0.012
    stall_capture_m: 0.004
    abort_capture_m: 0.005
    abort_fold_max: 0.7
    wheel_kp_nmprad: 300
    wheel_kd_nmsprad: 6
    contact_clearance_m: 0.004
    kneeling_clearance_m: 0.01
    soften_s: 0.25
    rearm_s: 0.5
    descent_tau_s: 0.01
    landing_stiffness: 0.02
    landing_damping: 0.1
    catch_s: 0.05
    catch_damping: 2
    landing_s: 1.5
    still_com_speed_mps: 0.01
    still_s: 0.2
    fall_timeout_s: 3
    support_period: 5
    posture_tolerance_rad: 0.05
  crawl:
    height_rate_mps: 0.05
    accel_mps2: 0.5
    hip_roll_rate_radps: 0.5
    turn_min_speed_mps: 0.02
    min_radius_m: 2
    wheel_kd_nmsprad: 8
  motion:
    min_margin_m: 0.02
    min_clearance_m: 0.005
    margin_every: 50
  standup:
    lean:
      wind_com_x_m: 0.185
      wind_s: 1.5
      settle_s: 0.2
      lean_com_x_m: 0.1
      lean_s: 0.55
      com_gain_per_s: 5
      hip_margin_rad: 0.0174533
      wheel_kp_nmprad: 300
      wheel_kd_nmsprad: 6
      lift_clearance_m: 0.004
      lift_load_fraction: 0.9
      lift_cycles: 3
      timeout_s: 1
      support_period: 5
    catch:
      posture_s: 2
      lqr_theta_rad: 0.05
      lqr_travel_m: 0.3
      lqr_theta_rate_radps: 0.5
      travel_error_max_m: 0.05
      lqr_travel_rate_mps: 0.2
      lqr_wheel_torque_nm: 30
      hip_bandwidth_radps: 20
      hip_damping: 0.9
      gain_points: 12
      weight_rate: 0.001
      weight_acceleration: 1
      weight_torque: 0.001
      rate_horizon_s: 0.1
      range_horizon_s: 0.15
      torque_fraction: 0.95
      hip_rate_max_radps: 8
      wheel_rate_max_radps: 30
      slow_theta_rad: 0.03
      stop_theta_rad: 0.08
      observer_bandwidth_radps: 4
      bias_limit_m: 0.02
      heading_kp_nmprad: 20
      heading_kd_nmsprad: 2
      support_period: 5
    handover:
      com_x_m: 0.004
      vx_mps: 0.02
      pitch_rate_radps: 0.06
      dwell_s: 0.1
    target_height_m: 0.72
    recontact_clearance_m: 0.002
    recontact_grace_s: 0.05
    fall_theta_rad: 0.6
    qp_failures_max: 50
    handover_timeout_s: 3
  autonomy:
    balance_margin_m: 0.15
    crawl_margin_m: 0.03
    impassable_margin_m: 0.03
    ready_gap_m: 0.5
    kneel_slide_m: 0.12
    stop_gap_m: 0.4
    decel_mps2: 0.4
    approach_gain_per_s: 0.7
    crawl_speed_mps: 0.3
    reverse_speed_mps: 0.2
    lookahead_m: 1
    entry_gap_m: 0.05
    stand_horizon_m: 3
    rear_clearance_m: 0.8
    sight_m: 6
    settle_s: 0.5
    still_mps: 0.03
    at_point_m: 0.1
    height_tol_m: 0.005
  ceiling:
    column_m: 0.05
    row_m: 0.02
    top_m: 2.4
    length_m: 24
    floor_tol_m: 0.1
    rising_rad: 0.05
    occupied_hits: 1.5
    fade: 0.8
    below_hits: 3
    history_s: 0.25
expectations:
  - {metric: fell, equals: false}
  - {metric: v_rmse_mps, max: 0.05, name: "speed tracking"}
  - {metric: support_margin_min_m, min: 0.0}
"""


def write(tmp_path: Path, text: str, filename: str = "x.yaml") -> Path:
    path = tmp_path / filename
    path.write_text(text, encoding="utf-8")
    return path


def error_of(name_or_path: str | Path) -> str:
    """The message of the ScenarioError that loading raises, checked to be one line."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(name_or_path))
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message
    return message


def error_for(tmp_path: Path, data: dict[str, Any]) -> str:
    """The message for a scenario made of MINIMAL with `data`'s top-level keys on top."""
    path = write(tmp_path, yaml.safe_dump({**MINIMAL, **data}))
    return error_of(path).removeprefix(f"{path}: ")


# --- files and YAML ------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "missing.yaml"
    assert error_of(path) == f"{path}: file not found"


def test_malformed_yaml_names_line_and_column(tmp_path: Path) -> None:
    path = write(tmp_path, "description: x\nduration_s: 1\n  world: 3\n", "bad.yaml")
    assert error_of(path) == (
        f"{path}: line 3, column 8: malformed YAML (mapping values are not allowed here)"
    )


def test_duplicate_key_is_malformed(tmp_path: Path) -> None:
    path = write(tmp_path, "description: x\nduration_s: 1\nduration_s: 2\n")
    assert (
        error_of(path) == f"{path}: line 3, column 1: malformed YAML (duplicate key 'duration_s')"
    )


@pytest.mark.parametrize("text", ["", "\n# only a comment\n"], ids=["empty", "comment-only"])
def test_empty_file(tmp_path: Path, text: str) -> None:
    path = write(tmp_path, text)
    assert error_of(path) == f"{path}: file is empty (a scenario needs description and duration_s)"


@pytest.mark.parametrize(("text", "kind"), [("- a\n- b\n", "list"), ("hello\n", "str")])
def test_top_level_not_a_mapping(tmp_path: Path, text: str, kind: str) -> None:
    path = write(tmp_path, text)
    assert error_of(path) == f"{path}: the top level must be a mapping of keys, got {kind}"


def test_unknown_scenario_name_lists_builtins() -> None:
    assert error_of("nope") == f"nope: unknown scenario (built-ins: {', '.join(builtin_names())})"
    assert {"crawl_rest", "passive_fall"} <= set(builtin_names())


def test_name_and_source_are_not_yaml_keys(tmp_path: Path) -> None:
    assert error_for(tmp_path, {"name": "other"}) == (
        "name: unknown key (it is set from the file name)"
    )


# --- keys, types and ranges ------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        pytest.param(
            {"durration_s": 1.0},
            "durration_s: unknown key (did you mean 'duration_s'?)",
            id="unknown-top-level-key",
        ),
        pytest.param({"world": {"foo": 1}}, "world.foo: unknown key", id="unknown-nested-key"),
        pytest.param(
            {"world": {"tunnels": [{**TUNNEL, "clearence_m": 0.5}]}},
            "world.tunnels[0].clearence_m: unknown key (did you mean 'clearance_m'?)",
            id="unknown-key-in-list-entry",
        ),
        pytest.param(
            {"duration_s": "abc"},
            "duration_s: input should be a valid number, got 'abc'",
            id="wrong-type-number",
        ),
        pytest.param(
            {"seed": 1.5}, "seed: input should be an integer, got 1.5", id="wrong-type-integer"
        ),
        pytest.param(
            {"world": {"tunnels": 5}},
            "world.tunnels: input should be a list, got 5",
            id="wrong-type-list",
        ),
        pytest.param(
            {"robot": [1, 2]}, "robot: input should be a mapping, got [1, 2]", id="wrong-type-map"
        ),
        pytest.param(
            {"autonomy": {"enabled": "maybe"}},
            "autonomy.enabled: input should be true or false, got 'maybe'",
            id="wrong-type-bool",
        ),
        pytest.param(
            {"duration_s": True}, "duration_s: must be a number, got true", id="bool-for-number"
        ),
        pytest.param(
            {"robot": {"perturbation": {"com_offset_m": [0.0, True, 0.0]}}},
            "robot.perturbation.com_offset_m: must be a number, got [0.0, True, 0.0]",
            id="bool-in-vector",
        ),
        pytest.param(
            {"autonomy": {"enabled": 1}},
            "autonomy.enabled: input should be true or false, got 1",
            id="number-for-bool",
        ),
        pytest.param(
            {"world": {"tunnels": [{**TUNNEL, "clearance_m": -0.1}]}},
            "world.tunnels[0].clearance_m: must be greater than 0, got -0.1",
            id="negative-clearance",
        ),
        pytest.param(
            {"world": {"ground": {"friction": -0.5}}},
            "world.ground.friction: must be at least 0, got -0.5",
            id="friction-below-0",
        ),
        pytest.param(
            {"duration_s": 0}, "duration_s: must be greater than 0, got 0", id="duration-0"
        ),
        pytest.param(
            {"duration_s": math.inf}, "duration_s: must be a finite number, got inf", id="inf"
        ),
        pytest.param(
            {"sensors": {"latency_ms": -1}},
            "sensors.latency_ms: must be at least 0, got -1",
            id="negative-latency",
        ),
        pytest.param(
            {"sensors": {"latency_ms": 51}},
            "sensors.latency_ms: must be at most 50, got 51",
            id="latency-above-50",
        ),
        pytest.param(
            {"sensors": {"command_latency_ms": 11}},
            "sensors.command_latency_ms: must be at most 10, got 11",
            id="command-latency-above-10",
        ),
        pytest.param(
            {"sensors": {"command_latency_ms": -1}},
            "sensors.command_latency_ms: must be at least 0, got -1",
            id="negative-command-latency",
        ),
        pytest.param(
            {"sensors": {"model": "perfect"}},
            "sensors.model: must be one of 'realistic' or 'ideal', got 'perfect'",
            id="unknown-sensor-model",
        ),
        pytest.param(
            {"sensors": {"model": "ideal", "noise_scale": 2.0}},
            "sensors.noise_scale: only for model realistic (ideal sensors have no noise)",
            id="noise-scale-ideal",
        ),
        pytest.param(
            {"operator": {"path": {"waypoints_m": [[0, 0], [1001, 0]], "speed_mps": 0.3}}},
            "operator.path.waypoints_m[1][0]: must be at most 1000, got 1001",
            id="waypoint-outside-the-world",
        ),
        pytest.param(
            {"operator": {"path": {"waypoints_m": [[0, 0], [1, 0], [1, 0]], "speed_mps": 0.3}}},
            "operator.path.waypoints_m[2]: repeats waypoints_m[1]: [1.0, 0.0]",
            id="waypoint-repeated",
        ),
        pytest.param(
            {"world": {"boxes": [{"pos_m": [2.0, 0.0, 0.1], "size_m": [1.0, 1.0, 0.2]}]},
             "operator": {"path": {"waypoints_m": [[0, 0], [2.2, 0.1], [4, 0]],
                                   "speed_mps": 0.3}}},
            "operator.path.waypoints_m[1]: unreachable: (2.2, 0.1) m is inside world.boxes[0]",
            id="waypoint-in-a-box",
        ),
        pytest.param(
            {"operator": {"path": {"start": {"x_m": 990.0}, "segments": [{"straight_m": 20.0}],
                                   "speed_mps": 0.3}}},
            "operator.path.segments: the course leaves the world: it reaches (1010, 0) m, "
            "beyond +-1000 m",
            id="course-outside-the-world",
        ),
        pytest.param(
            {"operator": {"path": {"start": {"x_m": 1.0}, "waypoints_m": [[0, 0], [1, 0]],
                                   "speed_mps": 0.3}}},
            "operator.path.start: start and segments go together (a course from start)",
            id="start-without-segments",
        ),
        pytest.param(
            {"operator": {"path": {"waypoints_m": [[0, 0], [1, 0]], "speed_mps": 2.5}}},
            "operator.path.speed_mps: must be at most 2, got 2.5",
            id="path-too-fast",
        ),
        pytest.param(
            {"world": {"slopes": [{"start_x_m": 0, "length_m": 1, "width_m": 1, "angle_deg": 30}]}},
            "world.slopes[0].angle_deg: must be less than 30, got 30",
            id="slope-too-steep",
        ),
        pytest.param(
            {"world": {"boxes": [{"pos_m": [1, 2], "size_m": [1, 1, 1]}]}},
            "world.boxes[0].pos_m: must be a list of 3 numbers, got [1, 2]",
            id="vector-length",
        ),
        pytest.param(
            {"world": {"boxes": [{"pos_m": [1, 2, 3], "size_m": [1, 0, 1]}]}},
            "world.boxes[0].size_m[1]: must be greater than 0, got 0",
            id="vector-element",
        ),
        pytest.param(
            {"robot": {"initial": {"mode": "fly"}}},
            "robot.initial.mode: must be one of 'passive', 'hold', 'balance', 'crawl' or 'kneel', "
            "got 'fly'",
            id="unknown-mode",
        ),
        pytest.param(
            {"autonomy": {"enabled": True}},
            "sensors.rangefinders: autonomy.enabled needs a rangefinder to see the way, e.g. "
            "[{part: urg_04lx}] (on the head)",
            id="autonomy-without-sensors",
        ),
        pytest.param(
            {"sensors": {"rangefinders": [{"pos_m": [0.0, 0.0, 0.3]}]}},
            "sensors.rangefinders[0].pos_m: inside the robot: 80 mm deep in the torso's shape "
            "'torso'",
            id="rangefinder-inside-the-torso",
        ),
        pytest.param(
            {"sensors": {"rangefinders": [{"body": "left_thigh", "pos_m": [0.0, 0.0, -0.6]}]}},
            "sensors.rangefinders[0].pos_m: 0.280 m from the left_thigh's nearest shape "
            "('left_thigh'): a rangefinder is mounted on the body, within 0.1 m of it",
            id="rangefinder-on-a-boom",
        ),
        pytest.param(
            {"sensors": {"rangefinders": [{"body": "left_calf"}]}},
            "sensors.rangefinders[0].pos_m: missing required key (the default is on the head, "
            "for body torso)",
            id="rangefinder-off-the-head-without-a-place",
        ),
        pytest.param(
            {"sensors": {"rangefinders": [{"body": "tail"}]}},
            "sensors.rangefinders[0].body: must be a robot body (torso, left_thigh, left_calf, "
            "left_wheel, right_thigh, right_calf, right_wheel, left_upper_arm, left_forearm, "
            "left_wrist_wheel, right_upper_arm, right_forearm, right_wrist_wheel), got 'tail'",
            id="rangefinder-on-no-body",
        ),
        pytest.param(
            {"sensors": {"rangefinders": [{"part": "kinect"}]}},
            "sensors.rangefinders[0].part: must be one of 'urg_04lx', got 'kinect'",
            id="rangefinder-unknown-part",
        ),
    ],
)
def test_bad_value(tmp_path: Path, data: dict[str, Any], expected: str) -> None:
    assert error_for(tmp_path, data) == expected


def test_missing_required_key(tmp_path: Path) -> None:
    path = write(tmp_path, "description: no duration\n")
    assert error_of(path) == f"{path}: duration_s: missing required key"


def test_missing_nested_required_key(tmp_path: Path) -> None:
    tunnel = {"width_m": 0.8, "segments": [{"straight_m": 1.0}]}
    assert error_for(tmp_path, {"world": {"tunnels": [tunnel]}}) == (
        "world.tunnels[0].clearance_m: missing required key"
    )


def test_several_problems_name_the_first_and_count_the_rest(tmp_path: Path) -> None:
    assert error_for(tmp_path, {"duration_s": -1, "seed": -1}) == (
        "duration_s: must be greater than 0, got -1 (and 1 more problem)"
    )


# --- rules across keys -----------------------------------------------------------------


def test_tunnel_needs_a_segment(tmp_path: Path) -> None:
    assert error_for(tmp_path, {"world": {"tunnels": [{**TUNNEL, "segments": []}]}}) == (
        "world.tunnels[0].segments: must have at least 1 item, got 0"
    )


def test_segment_is_straight_or_arc_not_both(tmp_path: Path) -> None:
    segment = {"straight_m": 1.0, "arc_radius_m": 2.0, "angle_deg": 90}
    assert error_for(tmp_path, {"world": {"tunnels": [{**TUNNEL, "segments": [segment]}]}}) == (
        "world.tunnels[0].segments[0].arc_radius_m: a segment is either straight_m or an arc, "
        "not both"
    )


def test_arc_needs_its_angle(tmp_path: Path) -> None:
    segments = [{"straight_m": 1.0}, {"arc_radius_m": 2.0}]
    assert error_for(tmp_path, {"world": {"tunnels": [{**TUNNEL, "segments": segments}]}}) == (
        "world.tunnels[0].segments[1].angle_deg: missing required key (an arc needs both)"
    )


@pytest.mark.parametrize("angle", [0.0, 361.0, -400.0])
def test_arc_angle_range(tmp_path: Path, angle: float) -> None:
    segments = [{"arc_radius_m": 2.0, "angle_deg": angle}]
    assert error_for(tmp_path, {"world": {"tunnels": [{**TUNNEL, "segments": segments}]}}) == (
        f"world.tunnels[0].segments[0].angle_deg: must be non-zero and at most 360 in size, "
        f"got {angle!r}"
    )


def test_arc_radius_exceeds_half_the_width(tmp_path: Path) -> None:
    segments = [{"straight_m": 1.0}, {"arc_radius_m": 0.4, "angle_deg": 90}]
    assert error_for(tmp_path, {"world": {"tunnels": [{**TUNNEL, "segments": segments}]}}) == (
        "world.tunnels[0].segments[1].arc_radius_m: must be greater than width_m / 2 (0.4), got 0.4"
    )


def test_timeline_in_time_order(tmp_path: Path) -> None:
    timeline = [{"t_s": 1.0, "v_mps": 1.0}, {"t_s": 2.0, "v_mps": 0.0}, {"t_s": 1.5, "v_mps": 0.5}]
    assert error_for(tmp_path, {"operator": {"timeline": timeline}}) == (
        "operator.timeline[2].t_s: entries must be in time order, got 1.5 after 2"
    )


def test_timeline_within_duration(tmp_path: Path) -> None:
    timeline = [{"t_s": 1.0, "v_mps": 1.0}, {"t_s": 6.0, "v_mps": 0.0}]
    assert error_for(tmp_path, {"operator": {"timeline": timeline}}) == (
        "operator.timeline[1].t_s: must be at most duration_s (5), got 6"
    )


def test_timeline_entry_sets_something(tmp_path: Path) -> None:
    assert error_for(tmp_path, {"operator": {"timeline": [{"t_s": 1.0, "ramp_s": 1.0}]}}) == (
        "operator.timeline[0]: sets nothing: give request or one of v_mps, yaw_rate_radps, "
        "com_height_m, torso_height_m, hip_roll_deg"
    )


def test_path_needs_exactly_one_source(tmp_path: Path) -> None:
    path = {"waypoints_m": [[0, 0], [1, 0]], "follow_tunnel": 0, "speed_mps": 0.3}
    assert error_for(tmp_path, {"world": {"tunnels": [TUNNEL]}, "operator": {"path": path}}) == (
        "operator.path: give exactly one of waypoints_m, segments or follow_tunnel"
    )


def test_follow_tunnel_index_exists(tmp_path: Path) -> None:
    path = {"follow_tunnel": 1, "speed_mps": 0.3}
    assert error_for(tmp_path, {"world": {"tunnels": [TUNNEL]}, "operator": {"path": path}}) == (
        "operator.path.follow_tunnel: no tunnel 1 (world.tunnels has 1)"
    )


def test_push_body_is_a_robot_body(tmp_path: Path) -> None:
    push = {"t_s": 1.0, "body": "head", "force_n": [1, 0, 0], "duration_s": 0.1}
    assert error_for(tmp_path, {"disturbances": {"pushes": [push]}}) == (
        f"disturbances.pushes[0].body: must be a robot body ({', '.join(ROBOT_BODIES)}), got 'head'"
    )


def test_push_duration_positive(tmp_path: Path) -> None:
    push = {"t_s": 1.0, "force_n": [1, 0, 0], "duration_s": 0.0}
    assert error_for(tmp_path, {"disturbances": {"pushes": [push]}}) == (
        "disturbances.pushes[0].duration_s: must be greater than 0, got 0.0"
    )


def test_initial_pose_fits_mode(tmp_path: Path) -> None:
    initial = {"mode": "balance", "pose": "crawl"}
    assert error_for(tmp_path, {"robot": {"initial": initial}}) == (
        "robot.initial.pose: mode balance starts from pose stand or squat, got 'crawl'"
    )


def test_initial_height_fits_pose(tmp_path: Path) -> None:
    initial = {"mode": "hold", "pose": "crawl", "com_height_m": 0.7}
    assert error_for(tmp_path, {"robot": {"initial": initial}}) == (
        "robot.initial.com_height_m: only for pose stand or squat"
    )


@pytest.mark.parametrize(
    ("expectation", "expected"),
    [
        ({"metric": "fell"}, "expectations[0]: give at least one of min, max or equals"),
        (
            {"metric": "x", "equals": 1, "max": 2},
            "expectations[0].equals: cannot be combined with min or max",
        ),
        (
            {"metric": "x", "min": 2, "max": 1},
            "expectations[0].max: must be at least min (2), got 1",
        ),
        (
            {"metric": "x", "equals": [1]},
            "expectations[0].equals: must be true, false, a number or a string, got [1]",
        ),
    ],
    ids=["no-bound", "equals-and-max", "min-above-max", "equals-not-scalar"],
)
def test_bad_expectation(tmp_path: Path, expectation: dict[str, Any], expected: str) -> None:
    assert error_for(tmp_path, {"expectations": [expectation]}) == expected


def test_description_is_one_line(tmp_path: Path) -> None:
    assert error_for(tmp_path, {"description": "two\nlines"}) == "description: must be one line"


# --- valid files -----------------------------------------------------------------------


def test_full_example_loads_with_its_values(tmp_path: Path) -> None:
    s = load_scenario(str(write(tmp_path, FULL, "full.yaml")))
    assert (s.name, s.source) == ("full", str(tmp_path / "full.yaml"))
    assert (s.description, s.duration_s, s.seed) == ("every key", 12.5, 3)
    assert s.world.ground.friction == 0.8
    tunnel = s.world.tunnels[0]
    assert (tunnel.start.x_m, tunnel.start.y_m, tunnel.start.yaw_deg) == (1.0, -0.5, 10.0)
    assert (tunnel.clearance_m, tunnel.width_m, tunnel.wall_thickness_m) == (0.6, 0.8, 0.1)
    assert [seg.kind for seg in tunnel.segments] == ["straight", "arc"]
    assert tunnel.segments[0].straight_m == 2.0
    assert (tunnel.segments[1].arc_radius_m, tunnel.segments[1].angle_deg) == (2.5, -90.0)
    box = s.world.boxes[0]
    assert (box.pos_m, box.size_m, box.yaw_deg) == ((3.0, 0.0, 0.1), (0.2, 1.0, 0.2), 15.0)
    slope = s.world.slopes[0]
    assert (slope.start_x_m, slope.length_m, slope.width_m, slope.angle_deg) == (3, 2, 3, -5)
    ini = s.robot.initial
    assert (ini.mode, ini.pose, ini.com_height_m, ini.torso_height_m) == (
        "balance",
        "squat",
        0.5,
        None,
    )
    assert (ini.x_m, ini.y_m, ini.yaw_deg, ini.pitch_deg) == (0.1, 0.2, 45.0, 1.5)
    p = s.robot.perturbation
    assert (p.mass_scale, p.com_offset_m, p.link_length_scale) == (1.1, (0.01, 0.02, 0.03), 0.95)
    assert (p.friction_scale, p.torque_limit_scale) == (0.0, 0.8)
    sen = s.sensors
    assert (sen.model, sen.latency_ms, sen.command_latency_ms) == ("realistic", 50, 10)
    assert (sen.gyro_bias_radps, sen.noise_scale) == ((0.1, 0.2, 0.03), 2.0)
    first, second = s.operator.timeline
    assert (first.t_s, first.v_mps, first.yaw_rate_radps, first.com_height_m) == (0.5, 1, 0.1, 0.72)
    assert (first.ramp_s, first.request, first.torso_height_m) == (0.5, None, None)
    assert (second.torso_height_m, second.hip_roll_deg, second.request) == (
        0.35,
        -3.0,
        "kneel_to_crawl",
    )
    path = s.operator.path
    assert path is not None
    assert (path.waypoints_m, path.follow_tunnel, path.speed_mps) == (
        [(0, 0), (2, 0), (2, 1.5)],
        None,
        0.3,
    )
    push = s.disturbances.pushes[0]
    assert (push.t_s, push.body, push.force_n) == (2.0, "left_forearm", (80.0, 0.0, -1.0))
    assert (push.duration_s, push.point_m) == (0.1, (0.0, 0.0, 0.25))
    assert s.autonomy.enabled is False
    assert [(e.name, e.metric, e.min, e.max, e.equals) for e in s.expectations] == [
        ("fell", "fell", None, None, False),
        ("speed tracking", "v_rmse_mps", None, 0.05, None),
        ("support_margin_min_m", "support_margin_min_m", 0.0, None, None),
    ]


def test_defaults_fill_in(tmp_path: Path) -> None:
    s = load_scenario(str(write(tmp_path, yaml.safe_dump(MINIMAL), "minimal.yaml")))
    assert s.seed == 0
    assert s.world.ground.friction == 1.0
    assert (s.world.tunnels, s.world.boxes, s.world.slopes) == ([], [], [])
    ini = s.robot.initial
    assert (ini.mode, ini.pose, ini.com_height_m, ini.torso_height_m) == (
        "balance",
        "stand",
        None,
        None,
    )
    assert (ini.x_m, ini.y_m, ini.yaw_deg, ini.pitch_deg) == (0.0, 0.0, 0.0, 0.0)
    p = s.robot.perturbation
    assert (p.mass_scale, p.com_offset_m, p.link_length_scale) == (1.0, (0.0, 0.0, 0.0), 1.0)
    assert (p.friction_scale, p.torque_limit_scale) == (1.0, 1.0)
    assert s.sensors.model_dump() == {
        "model": "realistic",
        "latency_ms": 1,
        "command_latency_ms": 1,
        "gyro_bias_radps": None,
        "noise_scale": 1.0,
        "rangefinders": [],
    }
    assert (s.operator.timeline, s.operator.path) == ([], None)
    assert s.disturbances.pushes == []
    assert s.autonomy.enabled is False
    assert s.expectations == []


def test_nested_defaults_fill_in(tmp_path: Path) -> None:
    s = load_scenario(
        str(
            write(
                tmp_path,
                yaml.safe_dump(
                    {
                        **MINIMAL,
                        "world": {"tunnels": [TUNNEL]},
                        "robot": {"initial": {"mode": "crawl"}},
                        "operator": {"timeline": [{"t_s": 1.0, "request": "kneel"}]},
                        "disturbances": {
                            "pushes": [{"t_s": 1.0, "force_n": [1, 0, 0], "duration_s": 0.1}]
                        },
                    }
                ),
            )
        )
    )
    tunnel = s.world.tunnels[0]
    assert (tunnel.start.x_m, tunnel.start.y_m, tunnel.start.yaw_deg) == (0.0, 0.0, 0.0)
    assert tunnel.wall_thickness_m == 0.05
    assert s.robot.initial.pose == "crawl"  # the crawl mode's own pose
    assert s.operator.timeline[0].ramp_s == 0.0
    assert (s.disturbances.pushes[0].body, s.disturbances.pushes[0].point_m) == (
        "torso",
        (0.0, 0.0, 0.0),
    )


def test_number_written_without_a_dot_is_a_number(tmp_path: Path) -> None:
    # YAML 1.1 reads 1e-3 as a string; a scenario author means a number.
    path = write(tmp_path,
                 "description: x\nduration_s: 1\nsensors: {gyro_bias_radps: [1e-3, 0, 0]}\n")
    assert load_scenario(str(path)).sensors.gyro_bias_radps == (0.001, 0.0, 0.0)


def test_robot_bodies_are_the_links_with_mass() -> None:
    assert ROBOT_BODIES[0] == "torso"
    assert {"left_wheel", "right_wrist_wheel", "left_upper_arm"} <= set(ROBOT_BODIES)
    assert not any(name.endswith("_ankle") for name in ROBOT_BODIES)  # massless frames


# --- expectations ----------------------------------------------------------------------


def expectation(**bound: Any) -> Expectation:
    return Expectation.model_validate({"metric": "m", **bound})


@pytest.mark.parametrize(
    ("bound", "value", "ok"),
    [
        ({"equals": False}, False, True),
        ({"equals": False}, np.bool_(False), True),
        ({"equals": False}, True, False),
        ({"equals": False}, 0, False),  # a number is not a boolean
        ({"equals": 0}, 0, True),
        ({"equals": 0}, 0.5, False),
        ({"equals": "crawl"}, "crawl", True),
        ({"max": 0.01}, 0.01, True),
        ({"max": 0.01}, 0.0101, False),
        ({"min": 0.0}, np.float64(0.0), True),
        ({"min": 0.0}, -1e-9, False),
        ({"min": 0.0, "max": 1.0}, 0.5, True),
        ({"min": 0.0, "max": 1.0}, 1.5, False),
        ({"max": 0}, np.int64(0), True),
        ({"max": 1.0}, math.nan, False),
        ({"max": 1.0}, None, False),  # the run did not produce the metric
        ({"max": 1.0}, True, False),
        ({"max": 1.0}, "0.5", False),
    ],
)
def test_expectation_check(bound: dict[str, Any], value: Any, ok: bool) -> None:
    assert expectation(**bound).check(value) is ok


@pytest.mark.parametrize(
    ("bound", "text"),
    [
        ({"equals": True}, "== true"),
        ({"equals": 3}, "== 3.0"),
        ({"max": 0.05}, "<= 0.05"),
        ({"min": 0}, ">= 0"),
        ({"min": 0, "max": 1}, "0 .. 1"),
    ],
)
def test_expectation_bound_text(bound: dict[str, Any], text: str) -> None:
    assert expectation(**bound).bound == text


# --- built-ins -------------------------------------------------------------------------


def test_every_builtin_loads() -> None:
    descriptions = builtin_descriptions()
    assert list(descriptions) == builtin_names()
    for name in builtin_names():
        scenario = load_scenario(name)
        assert scenario.name == name
        assert descriptions[name] == scenario.description


def test_passive_fall() -> None:
    s = load_scenario("passive_fall")
    assert s.description == "the robot placed upright with zero torques falls"
    assert s.duration_s == 3.0
    assert (s.robot.initial.mode, s.robot.initial.pose, s.robot.initial.pitch_deg) == (
        "passive",
        "stand",
        2.0,
    )
    assert [(e.metric, e.equals) for e in s.expectations] == [("fell", True)]


def test_crawl_rest() -> None:
    s = load_scenario("crawl_rest")
    assert s.duration_s == 5.0
    ini = s.robot.initial
    assert (ini.mode, ini.pose, ini.torso_height_m) == ("hold", "crawl", 0.35)
    assert [(e.metric, e.min, e.max, e.equals) for e in s.expectations] == [
        ("fell", None, None, False),
        ("drift_m", None, 0.01, None),
        ("body_contacts", None, 0, None),
        ("static_support_margin_min_m", 0.0, None, None),
    ]


def test_builtin_by_path_is_the_same_scenario() -> None:
    by_name = load_scenario("crawl_rest")
    assert load_scenario(by_name.source) == by_name


# --- the documentation -----------------------------------------------------------------


def _model_in(annotation: Any) -> type[BaseModel] | None:
    """The scenario model inside an annotation such as X, X | None or list[X]."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        if (model := _model_in(arg)) is not None:
            return model
    return None


def schema_keys(model: type[BaseModel] = Scenario, prefix: str = "") -> set[str]:
    """Every YAML key the schema has, as dotted paths (list entries not indexed)."""
    keys = set()
    for name, field in model.model_fields.items():
        if model is Scenario and name in ("name", "source"):
            continue
        keys.add(prefix + name)
        if (sub := _model_in(field.annotation)) is not None:
            keys |= schema_keys(sub, f"{prefix}{name}.")
    return keys


def used_keys(data: Any, prefix: str = "") -> set[str]:
    """Every key a parsed YAML document sets, in the form of `schema_keys`."""
    if isinstance(data, list):
        return set().union(*(used_keys(item, prefix) for item in data))
    if not isinstance(data, dict):
        return set()
    return set().union(*({prefix + k} | used_keys(v, f"{prefix}{k}.") for k, v in data.items()))


def doc_examples() -> list[str]:
    return re.findall(r"^```yaml\n(.*?)^```", DOCS.read_text(encoding="utf-8"), re.M | re.S)


def test_full_example_here_uses_every_key() -> None:
    # Less the keys that the ones it sets exclude (pose squat, a waypoint path).
    unused = schema_keys() - used_keys(yaml.safe_load(FULL))
    course = {k for k in schema_keys() if k.startswith(("operator.path.start",
                                                         "operator.path.segments"))}
    assert unused == {"robot.initial.torso_height_m", "operator.path.follow_tunnel"} | course


def test_doc_examples_load_and_use_every_key(tmp_path: Path) -> None:
    examples = doc_examples()
    assert len(examples) >= 2
    for i, text in enumerate(examples):
        load_scenario(str(write(tmp_path, text, f"doc_example_{i}.yaml")))
    assert set().union(*(used_keys(yaml.safe_load(text)) for text in examples)) == schema_keys()


def test_doc_documents_every_key() -> None:
    text = DOCS.read_text(encoding="utf-8")
    # Keys appear in the tables as `key`, `parent.key` or `key.child`.
    leaves = {key.rsplit(".", 1)[-1] for key in schema_keys()}
    assert {leaf for leaf in leaves if not re.search(rf"[`.]{leaf}[`.]", text)} == set()


# --- controllers' tuning -----------------------------------------------------------------


@pytest.mark.parametrize(("controllers", "message"), [
    ({"lqr": {"thetaa": 3.0}}, "controllers.lqr.thetaa: unknown key (did you mean 'theta'?)"),
    ({"balanse": {}}, "controllers.balanse: unknown key (did you mean 'balance'?)"),
    ({"crawl": {"accel_mps2": 0.0}}, "controllers.crawl.accel_mps2: "),
    ({"kneel": {"tip_angle_rad": 4.0}}, "controllers.kneel.tip_angle_rad: "),
    ({"balance": {"schedule_period": 2.5}}, "controllers.balance.schedule_period: "),
    ({"motion": {"margin_every": True}}, "controllers.motion.margin_every: must be a number"),
    ({"lqr": {"yaw_lever": 1.0}}, "controllers.lqr.yaw_lever: unknown key"),
    ({"balance": {"h_min_m": 0.5, "h_max_m": 0.45}}, "controllers.balance.h_max_m: must be "
     "above balance.h_min_m (0.5), got 0.45"),
    ({"balance": {"h_max_m": 0.72, "stance_max_m": 0.71}}, "controllers.balance.stance_max_m: "
     "must be at least balance.h_max_m (0.72), got 0.71"),
    ({"kneel": {"lower_com_height_m": 0.8}}, "controllers.kneel.lower_com_height_m: must be "
     "within the balanced stances"),
    ({"kneel": {"soften_s": 0.3, "rearm_s": 0.3}}, "controllers.kneel.rearm_s: must be above "
     "kneel.soften_s (0.3 s), got 0.3"),
    ({"standup": {"handover": {"com_x_m": 0.0}}}, "controllers.standup.handover.com_x_m: "),
    ({"standup": {"handover": {"pitch_rate_radps": -0.1}}},
     "controllers.standup.handover.pitch_rate_radps: "),
    ({"standup": {"lean": {"wind_s": "slow"}}}, "controllers.standup.lean.wind_s: "),
    ({"standup": {"catch": {"lqr_thetaa_rad": 0.1}}},
     "controllers.standup.catch.lqr_thetaa_rad: unknown key (did you mean 'lqr_theta_rad'?)"),
    ({"standup": {"target_height_m": 0.8}}, "controllers.standup.target_height_m: must be "
     "within the balanced stances"),
])
def test_controller_tuning_is_validated_like_every_key(tmp_path: Path, controllers: dict,
                                                       message: str) -> None:
    assert error_for(tmp_path, {"controllers": controllers}).startswith(message)


def test_controller_tuning_reaches_the_controllers(tmp_path: Path) -> None:
    from wheelleg.control.types import Mode
    from wheelleg.eval.runner import prepare

    path = write(tmp_path, yaml.safe_dump({
        **MINIMAL, "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "controllers": {"balance": {"accel_max_mps2": 0.5}, "lqr": {"theta": 400.0},
                        "kneel": {"fall_s": 0.7},
                        "standup": {"handover": {"dwell_s": 0.2}, "lean": {"lean_s": 0.5}}}}))
    supervisor = prepare(load_scenario(str(path))).controller
    balance = supervisor.controller(Mode.BALANCE)
    assert balance.config.accel_max_mps2 == 0.5
    assert balance.config.h_max_m == 0.73  # unset: the default
    assert balance.schedule._Q_p[0, 0] == 400.0
    assert supervisor.controller(Mode.KNEEL).config.fall_s == 0.7
    standup = supervisor.controller(Mode.STANDUP).config
    assert standup.handover.dwell_s == 0.2 and standup.lean.lean_s == 0.5
    assert standup.handover.com_x_m == 0.004 and standup.catch.posture_s == 2.0  # defaults


def test_a_tuned_scenario_pickles_for_the_campaign_workers(tmp_path: Path) -> None:
    import pickle

    path = write(tmp_path, yaml.safe_dump({**MINIMAL, "controllers": {"crawl": {
        "accel_mps2": 0.3}, "standup": {"handover": {"vx_mps": 0.01}}}}))
    scenario = load_scenario(str(path))
    again = pickle.loads(pickle.dumps(scenario))
    assert again == scenario and again.controllers.crawl.accel_mps2 == 0.3
    assert again.controllers.standup.handover.vx_mps == 0.01
