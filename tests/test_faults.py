"""Fault injection: the schema of `disturbances.faults`, each fault's effect on the
observation and the drives (hand-checkable numbers), and closed-loop runs in which the
robot rides out mild faults and goes safe, logging why, on severe ones; never NaN."""

from __future__ import annotations

import json
from math import radians
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from closed_loop import closed_loop, open_loop
from wheelleg.control.events import Event
from wheelleg.control.posture import tilt_rad
from wheelleg.control.supervisor import IMU_TIMEOUT_S, TIP_OVER_RAD, Supervisor
from wheelleg.control.types import Command, Mode
from wheelleg.eval.records import OPERATOR_COLUMNS
from wheelleg.eval.runner import run_scenario
from wheelleg.eval.telemetry import read_telemetry
from wheelleg.loop import RunLoop
from wheelleg.models.crawl_kinematics import CRAWL_TORSO_PITCH_RAD
from wheelleg.robot.joints import ACTUATED, INDEX, N_ACTUATED
from wheelleg.scenarios import ScenarioError, load_scenario
from wheelleg.scenarios.loader import scenario_yaml
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.sensing import RAW
from wheelleg.sim.simulation import Simulation

KNEE = INDEX["left_knee"]


def scenario(faults: list[dict[str, Any]], **extra: Any) -> Scenario:
    """A passive robot, placed straight-legged and tipping: its readings change every
    cycle, so a held reading shows."""
    return Scenario.model_validate({
        "description": "fault test", "duration_s": 2.0,
        "robot": {"initial": {"mode": "passive", "pose": "stand", "pitch_deg": 3.0}},
        "disturbances": {"faults": faults}, **extra})


def placed(faults: list[dict[str, Any]], **extra: Any) -> Simulation:
    """The scenario's robot placed, with ideal sensors: the injector's effect on the
    readings is then all there is to see."""
    sim = Simulation(scenario(faults, **{"sensors": {"model": "ideal"}, **extra}))
    sim.place(np.zeros(N_ACTUATED), radians(3.0))
    return sim


# --- the schema ------------------------------------------------------------------------


def error(tmp_path: Path, fault: dict[str, Any]) -> str:
    """The loader's one-line message for a scenario with this one fault, less the file."""
    path = tmp_path / "f.yaml"
    path.write_text(yaml.safe_dump({"description": "x", "duration_s": 5.0,
                                    "disturbances": {"faults": [fault]}}), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(path))
    message = str(info.value)
    assert "\n" not in message
    return message.removeprefix(f"{path}: ")


WEAK = {"kind": "joint_weak", "t_s": 1.0, "duration_s": 1.0, "joint": "left_knee",
        "torque_scale": 0.5}


@pytest.mark.parametrize(("fault", "expected"), [
    ({"kind": "imu_frozen", "t_s": 1.0, "duration_s": 0.1},
     "kind: must be one of 'imu_freeze', 'imu_dropout', 'encoder_spike', 'joint_stuck', "
     "'joint_weak' or 'actuator_saturation', got 'imu_frozen'"),
    ({"kind": "imu_freeze", "duration_s": 0.1}, "t_s: missing required key"),
    ({"kind": "imu_freeze", "t_s": 1.0, "duration_s": 0.0},
     "duration_s: must be greater than 0, got 0.0"),
    ({"kind": "imu_freeze", "t_s": -1.0, "duration_s": 0.1}, "t_s: must be at least 0, got -1.0"),
    ({**WEAK, "joint": None}, "joint: missing required key (kind joint_weak needs it)"),
    ({**WEAK, "joint": "left_toe"},
     f"joint: must be an actuated joint ({', '.join(ACTUATED)}), got 'left_toe'"),
    ({**WEAK, "torque_scale": 1.5}, "torque_scale: must be at most 1, got 1.5"),
    ({**WEAK, "torque_scale": -0.1}, "torque_scale: must be at least 0, got -0.1"),
    ({**WEAK, "offset_deg": 2.0},
     "offset_deg: not a parameter of kind joint_weak (it takes joint, torque_scale)"),
    ({"kind": "imu_dropout", "t_s": 1.0, "duration_s": 0.1, "joint": "left_knee"},
     "joint: not a parameter of kind imu_dropout (it takes only t_s and duration_s)"),
    ({"kind": "actuator_saturation", "t_s": 1.0, "duration_s": 1.0},
     "torque_scale: missing required key (kind actuator_saturation needs it)"),
    ({"kind": "encoder_spike", "t_s": 1.0, "duration_s": 1.0, "joint": "left_knee"},
     "offset_deg: missing required key (kind encoder_spike needs it)"),
    ({"kind": "encoder_spike", "t_s": 1.0, "duration_s": 1.0, "joint": "left_knee",
      "offset_deg": 400.0}, "offset_deg: must be at most 360, got 400.0"),
    ({"kind": "encoder_spike", "t_s": 1.0, "duration_s": 1.0, "joint": "left_knee",
      "offset_deg": 5.0, "spike_rate_hz": 0}, "spike_rate_hz: must be greater than 0, got 0"),
    ({**WEAK, "torque": 0.5}, "torque: unknown key (did you mean 'torque_scale'?)"),
], ids=["kind", "no-t_s", "duration-0", "t-negative", "no-joint", "bad-joint", "scale-above-1",
        "scale-negative", "wrong-kind-param", "param-of-no-param-kind", "no-scale", "no-offset",
        "offset-too-big", "rate-0", "unknown-key"])
def test_bad_fault_is_one_line_naming_the_key(tmp_path: Path, fault: dict[str, Any],
                                              expected: str) -> None:
    assert error(tmp_path, fault) == f"disturbances.faults[0].{expected}"


def test_faults_survive_the_campaign_trial_file(tmp_path: Path) -> None:
    # A trial's scenario file drops unset (None) parameters; it must load back equal.
    s = scenario([WEAK, {"kind": "imu_freeze", "t_s": 0.5, "duration_s": 0.05},
                  {"kind": "encoder_spike", "t_s": 0.2, "duration_s": 0.3, "joint": "right_knee",
                   "offset_deg": -3.0, "spike_rate_hz": 10.0}])
    path = tmp_path / "unnamed.yaml"
    path.write_text(scenario_yaml(s), encoding="utf-8")
    assert load_scenario(path).disturbances.faults == s.disturbances.faults


# --- effects on the observation and the drives ------------------------------------------


def test_no_faults_no_injector_no_events() -> None:
    sim = placed([])
    assert sim.faults is None
    open_loop(sim, 10)
    assert sim.events == []


@pytest.mark.parametrize("kind", ["imu_freeze", "imu_dropout"])
def test_held_imu_repeats_the_last_reading_for_exactly_the_window(kind: str) -> None:
    sim = placed([{"kind": kind, "t_s": 0.1, "duration_s": 0.05}])
    seen, truth, age = [], [], []

    def record(loop: RunLoop) -> None:
        obs, sd = loop.observation, sim.data.sensordata
        seen.append(np.concatenate((obs.imu_gyro_radps, obs.imu_accel_mps2)))
        truth.append(sd[RAW["imu_gyro"].start:RAW["imu_accel"].stop].copy())
        age.append(obs.imu_age_s)

    open_loop(sim, 200, after_command=(record,))
    seen, truth, age = np.array(seen), np.array(truth), np.array(age)
    # Cycles 100..149 (t = 0.100..0.149 s) repeat cycle 99's reading exactly ...
    np.testing.assert_array_equal(seen[100:150], np.repeat(truth[99:100], 50, axis=0))
    # ... while the robot tips: the true gyro moved on.
    assert np.abs(truth[149, 1] - truth[99, 1]) > 1e-3
    np.testing.assert_array_equal(seen[:100], truth[:100])
    np.testing.assert_array_equal(seen[150:], truth[150:])
    if kind == "imu_dropout":
        # The driver knows the reading is old: 1 ms in the first held cycle, then + 1 ms.
        np.testing.assert_allclose(age[100:150], np.arange(1, 51) * 1e-3, atol=1e-9)
    else:
        assert not age.any()  # a frozen IMU looks fresh
    assert [(round(e.t_s, 6), e.kind, e.data["phase"]) for e in sim.events] == [
        (0.1, "fault", "start"), (0.15, "info", "end")]


def test_encoder_offset_reaches_the_controller_and_the_drive() -> None:
    sim = placed([{"kind": "encoder_spike", "t_s": 0.0, "duration_s": 1.0, "joint": "left_knee",
                   "offset_deg": 2.0}])
    obs = sim.observe()
    true_q = sim.data.qpos[sim.qadr]
    expected = true_q.copy()
    expected[KNEE] += radians(2.0)
    np.testing.assert_allclose(obs.q, expected, atol=1e-12)
    # MuJoCo's sensor data is left alone: the observation got a new array.
    np.testing.assert_allclose(sim.data.sensordata[sim._q], true_q, atol=1e-12)
    # Position control to the true angle: the drive, on the same encoder, pushes back
    # by kp times the 2 degree error: -100 N m/rad x 0.0349 rad = -3.49 N m.
    cmd = Command()
    cmd.kp[KNEE], cmd.q_ref[KNEE] = 100.0, true_q[KNEE]
    sim.apply(cmd)
    assert sim.tau[KNEE] == pytest.approx(-100.0 * radians(2.0), rel=1e-9)


def test_encoder_spikes_are_single_readings_at_the_rate_drawn_from_the_seed() -> None:
    fault = {"kind": "encoder_spike", "t_s": 0.0, "duration_s": 1.0, "joint": "left_knee",
             "offset_deg": -5.0, "spike_rate_hz": 50.0}

    def spikes(seed: int) -> tuple[np.ndarray, list[Event]]:
        sim = placed([fault], seed=seed)
        err = []
        open_loop(sim, 1000, after_command=(
            lambda loop: err.append(loop.observation.q - sim.data.sensordata[sim._q]),))
        sim.observe()  # the window closes
        return np.array(err), sim.events

    err, events = spikes(1)
    hit = err[:, KNEE] != 0.0
    np.testing.assert_allclose(err[hit, KNEE], radians(-5.0), atol=1e-12)
    assert not err[:, np.arange(N_ACTUATED) != KNEE].any()
    # 50 Hz over 1000 cycles: 50 expected, the binomial's sd is about 7.
    assert 25 < hit.sum() < 80
    assert events[-1].data["spikes"] == hit.sum()
    assert np.array_equal(spikes(1)[0][:, KNEE] != 0, hit)
    assert not np.array_equal(spikes(2)[0][:, KNEE] != 0, hit)


def test_weak_and_saturated_drives_give_their_share_of_the_limit() -> None:
    sim = placed([{"kind": "joint_weak", "t_s": 0.0, "duration_s": 1.0, "joint": "left_knee",
                   "torque_scale": 0.5},
                  {"kind": "joint_weak", "t_s": 0.0, "duration_s": 1.0, "joint": "right_elbow",
                   "torque_scale": 0.0},
                  {"kind": "actuator_saturation", "t_s": 0.5, "duration_s": 0.5,
                   "torque_scale": 0.2}])
    sim.observe()
    right_knee = INDEX["right_knee"]
    cmd = Command()
    cmd.tau_ff[KNEE] = cmd.tau_ff[right_knee] = 240.0  # under the knees' 250 N m
    sim.apply(cmd)
    # At rest: the left knee gives half of 250 N m, the right one all that is asked.
    assert sim.tau[KNEE] == pytest.approx(125.0)
    assert sim.tau[right_knee] == pytest.approx(240.0)
    assert sim.drives.saturated[KNEE] and not sim.drives.saturated[right_knee]
    assert cmd.tau_ff[KNEE] == 240.0  # the controller's command is not touched
    # Later, every drive at 20 % too, each asked far more than it has: scales multiply.
    open_loop(sim, 500)
    big = Command(tau_ff=np.full(N_ACTUATED, 1e4))
    q, dq = sim.data.sensordata[sim._q], sim.data.sensordata[sim._dq]
    full = sim.drives.torques(big, q, dq).copy()  # the healthy drives, same state
    sim.apply(big)
    scale = np.full(N_ACTUATED, 0.2)
    scale[KNEE], scale[INDEX["right_elbow"]] = 0.1, 0.0
    np.testing.assert_allclose(sim.tau, scale * full, rtol=1e-12, atol=1e-12)


def test_stuck_joint_holds_under_its_full_torque_then_frees() -> None:
    sim = placed([{"kind": "joint_stuck", "t_s": 0.1, "duration_s": 0.3, "joint": "left_knee"}])
    cmd = Command()
    cmd.tau_ff[KNEE] = 250.0  # the knee drive's whole torque, bending the knee
    q = []
    open_loop(sim, 700, cmd, after_step=(lambda loop: q.append(sim.data.qpos[sim.qadr[KNEE]]),))
    q = np.array(q)
    seized = sim.events[0].data["angle_rad"]
    assert q[98] < seized < q[101]  # it seized where it was at 0.1 s, moving
    assert np.abs(q[110:399] - seized).max() < 2e-3
    assert q[699] - q[399] > 0.2  # free again: 250 N m bends it


# --- closed loop -----------------------------------------------------------------------


def closed_loop_trace(s: Scenario, seconds: float) -> tuple[Simulation, Supervisor,
                                                              list[Event],
                                                              dict[str, np.ndarray]]:
    """Run the loop as the runner does; every event, and a trace of the true state."""
    trace: dict[str, list[Any]] = {"base_m": [], "base_quat": [], "tau": [], "estimate": [],
                                   "mode": []}

    def record(loop: RunLoop) -> None:
        sim, supervisor = loop.robot, loop.controller
        trace["base_m"].append(sim.data.qpos[:3].copy())
        trace["base_quat"].append(sim.data.qpos[3:7].copy())
        trace["tau"].append(sim.tau.copy())
        trace["estimate"].append(supervisor.estimate.copy())
        trace["mode"].append(supervisor.mode)

    loop, _ = closed_loop(s, seconds, after_step=(record,))
    return loop.robot, loop.controller, loop.events, {k: np.array(v) for k, v in trace.items()}


def balancing(faults: list[dict[str, Any]], **initial: Any) -> Scenario:
    return Scenario.model_validate({
        "description": "balance with faults", "duration_s": 10.0,
        "robot": {"initial": {"mode": "balance", "pose": "stand", **initial}},
        "operator": {"timeline": [{"t_s": 0.3, "v_mps": 1.0, "ramp_s": 0.5}]},
        "disturbances": {"faults": faults}})


def test_balance_rides_out_a_50_ms_imu_freeze_while_accelerating() -> None:
    s = balancing([{"kind": "imu_freeze", "t_s": 0.6, "duration_s": 0.05}])
    _, supervisor, events, trace = closed_loop_trace(s, 2.5)
    assert (trace["mode"] == Mode.BALANCE).all()
    assert trace["base_m"][:, 2].min() > 0.7  # upright throughout
    assert np.isfinite(trace["tau"]).all() and np.isfinite(trace["estimate"]).all()
    assert abs(supervisor.estimate[6] - 1.0) < 0.05  # and at its 1 m/s
    assert [e.kind for e in events] == ["fault", "info"]


def test_balance_rides_out_a_knee_at_a_quarter_of_its_torque(tmp_path: Path) -> None:
    result = run_scenario(load_scenario("fault_weak_knee"), tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    # The operator's setpoints it never gave are recorded as NaN: the rest is finite.
    numeric = [k for k, v in tel.items() if np.issubdtype(v.dtype, np.floating)
               and k not in OPERATOR_COLUMNS]
    assert all(np.isfinite(tel[k]).all() for k in numeric)
    weak, healthy = np.abs(tel["tau_left_knee"]), np.abs(tel["tau_right_knee"])
    faulted = tel["time_s"] >= 0.5
    # The left knee is held to 25 % of 250 N m and needs it all for a while (the squat
    # takes 64 N m); the right one takes more; the torso rolls under 3 degrees.
    assert weak[faulted].max() <= 62.5 + 1e-9
    assert np.count_nonzero(weak[faulted] > 62.4) > 500
    assert healthy[faulted].max() > 70.0
    assert np.abs(tel["torso_roll_rad"]).max() < 0.05


SEVERE = {
    "knee at 20 %, rising from a squat": (
        balancing([{"kind": "joint_weak", "t_s": 0.3, "duration_s": 5.0, "joint": "left_knee",
                    "torque_scale": 0.2}], pose="squat", com_height_m=0.48), 2.5),
    "1 s IMU freeze": (balancing([{"kind": "imu_freeze", "t_s": 0.6, "duration_s": 1.0}]), 2.0),
    "seized wheel": (balancing([{"kind": "joint_stuck", "t_s": 0.6, "duration_s": 5.0,
                                 "joint": "left_wheel"}]), 2.5),
}


@pytest.mark.parametrize("case", list(SEVERE))
def test_balance_goes_safe_on_a_severe_fault_and_says_why(case: str) -> None:
    s, seconds = SEVERE[case]
    _, supervisor, events, trace = closed_loop_trace(s, seconds)
    assert supervisor.mode is Mode.SAFE
    injected, detected = (e for e in events if e.kind == "fault")
    assert injected.data["injected"] and injected.t_s == pytest.approx(s.disturbances.faults[0].t_s)
    assert "fall detected" in detected.message and detected.t_s > injected.t_s
    assert np.isfinite(trace["tau"]).all() and np.isfinite(trace["estimate"]).all()
    # The frozen IMU hides the fall until it comes back (1.6 s); then the attitude,
    # lost by far, is re-aligned to the accelerometer once the reading, less the
    # kinematic acceleration, has been gravity alone for 50 ms (the robot down and at
    # rest), and the fall seen within 0.4 s.
    if case == "1 s IMU freeze":
        assert 1.6 < detected.t_s < 2.0


def kneel_phases(run_dir: Path) -> dict[str, float]:
    """When [s] each kneeling phase began, from a run folder's event log."""
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    return {e["data"].get("phase"): e["t_s"] for e in events if e["kind"] == "info"}


@pytest.mark.parametrize("impulse_ns", [10.0, 13.0])
def test_kneel_rides_out_a_push_during_its_fall(tmp_path: Path, impulse_ns: float) -> None:
    """The scenario's push from the front halfway down (10 N s), and a harder one (13 N s,
    which on the real parts had left the CoM hovering over the axle for a second): the
    fold, kept to the fall, stops with it, the fall heads back over the axle, the balance
    controller catches the robot and the second try lands. (Before the fold was kept to
    the fall it finished over the stalled fall; the nominal robot landed on the first
    try, and a slower one went over its knees.)"""
    s = load_scenario("push_during_kneel")
    push = s.disturbances.pushes[0]
    push = push.model_copy(update={"force_n": (-impulse_ns / push.duration_s, 0.0, 0.0)})
    s = s.model_copy(update={"disturbances": s.disturbances.model_copy(
        update={"pushes": [push]})})
    result = run_scenario(s, tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text()
              .splitlines()]
    falls = [e["t_s"] for e in events if e["data"].get("phase") == "fall"]
    retry = next(e for e in events if "balancing again" in e["message"])
    assert len(falls) == 2 and falls[0] < push.t_s < retry["t_s"] < falls[1]
    assert not [e for e in events if e["kind"] == "fault"]


def test_a_fall_pushed_back_over_the_axle_is_caught_and_kneeling_tries_again(
        tmp_path: Path) -> None:
    """A 6 N s push from the front while the wheels turn back (6.6 s), then the scenario's
    10 N s at 7.0 s: the fall heads back over the axle. Timed open-loop, the fold went
    on and the robot tipped backward into the safe mode; now the kneel controller sees
    the capture point go behind the axle, the balance controller catches the robot, and
    the second try lands."""
    s = load_scenario("push_during_kneel")
    extra = s.disturbances.pushes[0].model_copy(update={"t_s": 6.6, "force_n": (-60.0, 0.0,
                                                                                0.0)})
    s = s.model_copy(update={"disturbances": s.disturbances.model_copy(
        update={"pushes": [extra, *s.disturbances.pushes]})})
    result = run_scenario(s, tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text()
              .splitlines()]
    assert not [e for e in events if e["kind"] == "fault"]
    retry = next(e for e in events if "balancing again" in e["message"])
    assert retry["data"]["capture_m"] < 0.0  # headed behind the axle
    tips = [e["t_s"] for e in events if e["data"].get("phase") == "tip"]
    assert len(tips) == 2 and tips[0] < retry["t_s"] < tips[1]


def test_a_robot_whose_torso_com_lies_behind_the_model_is_caught_when_pushed_back(
        tmp_path: Path) -> None:
    """Trial 42 of the 200-trial `push_during_kneel` campaign at 82be20a, its draws
    resolved: the torso CoM 7.9 mm behind the nominal one's, 14 ms of latency. Balanced,
    the estimate puts the CoM 5 mm ahead of the axle it is over, and the scenario's push
    sends the fall back over the axle at 0.64 of the fold. Read from the biased estimate
    the capture point stayed ahead, and 0.64 was past the last stage given back to
    balance: the braked robot tipped backward into the safe mode. Counted from where the
    estimate put the CoM when the tip began, it heads back, and the second try lands (the
    fold, kept to the fall since, stops with it and the fall heads back at 0.47)."""
    s = load_scenario("push_during_kneel")
    robot = s.robot.model_copy(update={"perturbation": s.robot.perturbation.model_copy(update={
        "mass_scale": 1.0034167418417639, "link_length_scale": 1.0014071303121044,
        "com_offset_m": (-0.007863682836286079, 0.002894387066885282, 0.0014480239506431195),
        "friction_scale": 0.904847565214509, "torque_limit_scale": 0.9132425181668165})})
    sensors = s.sensors.model_copy(update={
        "latency_ms": 14, "command_latency_ms": 2, "noise_scale": 1.388204084302329,
        "gyro_bias_radps": (0.0002948104562432479, -0.0005980233319588427,
                            0.0003773298605419174)})
    s = s.model_copy(update={"seed": 4053713630, "robot": robot, "sensors": sensors})
    result = run_scenario(s, tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text()
              .splitlines()]
    retry = next(e for e in events if "balancing again" in e["message"])
    assert retry["data"]["capture_m"] < 0.0  # headed behind the axle it is over
    tip = next(e for e in events if e["data"].get("phase") == "tip")
    assert tip["data"]["com_x_still_m"] > 0.003  # the estimate's bias over the axle


def test_pads_stopped_short_by_a_push_are_held_stiff_until_the_fall_goes_on(
        tmp_path: Path) -> None:
    """Trial 0 of the 200-trial `push_during_kneel` campaign at c52d4d6, its draws
    resolved: the torso CoM 8.7 mm forward, 1 ms of latency, no push but the scenario's.
    The legs had gone soft for the touch-down when the push stopped the fall with the pads
    6 cm up; on soft legs the torso flopped forward over them for 0.8 s and the robot
    went over its knees at 0.9 m/s. Stiff again where they are until the fall goes on,
    the legs bring the pads down."""
    s = load_scenario("push_during_kneel")
    robot = s.robot.model_copy(update={"perturbation": s.robot.perturbation.model_copy(update={
        "mass_scale": 1.0065131765561464, "link_length_scale": 1.0050931576122482,
        "com_offset_m": (0.008708662739533418, -0.00040250905834921837, 0.005416669939064967),
        "friction_scale": 1.1891207569896172, "torque_limit_scale": 0.9848542580865237})})
    sensors = s.sensors.model_copy(update={
        "latency_ms": 1, "command_latency_ms": 1, "noise_scale": 1.3422997155934708,
        "gyro_bias_radps": (0.0007719830346379634, -0.0007172775897639448,
                            -0.00011450846805240752)})
    s = s.model_copy(update={"seed": 3581274545, "robot": robot, "sensors": sensors})
    result = run_scenario(s, tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    assert result.metrics["impact_vx_mps"] < 0.6


def shove_from_behind(impulse_ns: float) -> Scenario:
    """From the lowered squat, so the fall starts at 0.45 s: a shove from behind at
    0.85 s, 0.8 of the way into the fold, high on the torso."""
    return Scenario.model_validate({
        "description": "shove from behind while kneeling down", "duration_s": 4.0,
        "robot": {"initial": {"mode": "balance", "pose": "squat", "com_height_m": 0.36}},
        "operator": {"timeline": [{"t_s": 0.2, "request": "kneel"}]},
        "disturbances": {"pushes": [{"t_s": 0.85, "force_n": [10 * impulse_ns, 0.0, 0.0],
                                     "duration_s": 0.1, "point_m": [0.0, 0.0, 0.25]}]},
        "expectations": [{"metric": "fell", "equals": False},
                         {"metric": "body_contacts", "max": 0},
                         {"metric": "kneel_com_x_m", "min": 0.078},
                         {"metric": "kneel_margin_rear_m", "min": 0.02}]})


def test_a_shove_from_behind_that_throws_the_robot_over_its_knees_ends_safe() -> None:
    """100 N s: the robot lands at 1.2 m/s and topples forward over its pads. The kneel
    says it failed, and how, before the torso touches the floor."""
    _, supervisor, events, trace = closed_loop_trace(shove_from_behind(100.0), 4.0)
    assert supervisor.mode is Mode.SAFE
    fault = next(e for e in events if e.kind == "fault")
    assert "kneel failed" in fault.message and fault.data == {"from": "kneel", "to": "safe"}
    said = next(e for e in events if e.message.startswith("kneel: over the knees"))
    touched = [e.t_s for e in events if e.kind == "contact" and e.data["part"] == "torso"]
    assert touched and said.t_s < min(touched)
    assert np.isfinite(trace["tau"]).all() and np.isfinite(trace["estimate"]).all()


def test_a_landing_rocked_back_onto_the_wheels_is_caught_by_them(tmp_path: Path) -> None:
    """60 N s: the robot lands at 0.9 m/s, pivots onto its pads with the wheels lifting,
    swings back onto its wheels and lifts the pads. On braked wheels it went on over
    them, its head to the floor behind (the kneel then said "back over the wheels" and
    went safe); rolled back under it, the wheels tip it forward onto its pads again."""
    result = run_scenario(shove_from_behind(60.0), tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    tel = read_telemetry(tmp_path / "telemetry.parquet")
    t, knees = tel["time_s"], tel["contacts_knee"]
    landed = t[np.flatnonzero(knees > 0)[0]]
    lifted = (t > landed + 0.3) & (knees == 0)
    assert lifted.sum() > 100  # the pads were off the ground for 0.1 s and more
    assert knees[-1] > 0


def test_a_robot_whose_fall_is_slow_lands_on_its_knees(tmp_path: Path) -> None:
    """Trial 86 of the 200-trial `kneel` campaign at cdea7e1, its robot from the lowered
    squat: 4.6 % light, its CoM 8.8 mm high, 12 ms of latency. Its fall is slower than
    the fold: with the fold let 0.15 ahead of the tilt, the legs went soft for the
    touch-down 0.6 s before it came, the torso flopped forward over the hovering pads and
    the robot went over its knees at 1.0 m/s. Held to its tilt, the fold ends as the
    pads come down."""
    s = Scenario.model_validate({
        "description": "a slow kneeling fall", "duration_s": 4.0, "seed": 1723671249,
        "robot": {"initial": {"mode": "balance", "pose": "squat", "com_height_m": 0.36},
                  "perturbation": {
                      "mass_scale": 0.9541033645501831, "link_length_scale": 0.9933110310704062,
                      "com_offset_m": [-0.0027019682021269253, 0.0037184366979758406,
                                       0.008804155932807497],
                      "friction_scale": 1.0104982686703006,
                      "torque_limit_scale": 0.9888845501310123}},
        "sensors": {"model": "realistic", "latency_ms": 12, "command_latency_ms": 1,
                    "noise_scale": 1.1764101765877264},
        "operator": {"timeline": [{"t_s": 0.2, "request": "kneel"}]},
        "expectations": [{"metric": "fell", "equals": False},
                         {"metric": "kneel_com_x_m", "min": 0.078},
                         {"metric": "kneel_margin_front_m", "min": 0.02},
                         {"metric": "impact_vx_mps", "max": 0.6},
                         {"metric": "knee_impact_force_peak_bw", "max": 2.5}]})
    result = run_scenario(s, tmp_path, plots=False)
    assert result.metrics["success"], result.metrics["expectations"]
    events = (tmp_path / "events.jsonl").read_text()
    assert "kneel: settled" in events  # within the 4 s run

def side_push_while_crawling(force_n: float) -> Scenario:
    return Scenario.model_validate({
        "description": "side push while crawling", "duration_s": 3.0,
        "robot": {"initial": {"mode": "crawl", "pose": "crawl", "torso_height_m": 0.35}},
        "disturbances": {"pushes": [{"t_s": 0.5, "force_n": [0.0, force_n, 0.0],
                                     "duration_s": 0.2}]}})


def test_crawl_rides_out_a_side_push_it_can_take() -> None:
    # 80 N s: the robot leans over onto its left wheels by 26 deg, rocks back and settles.
    _, _, events, trace = closed_loop_trace(side_push_while_crawling(400.0), 3.0)
    assert (trace["mode"] == Mode.CRAWL).all() and not events
    tilt = np.array([tilt_rad(q, CRAWL_TORSO_PITCH_RAD) for q in trace["base_quat"]])
    assert 0.4 < tilt.max() < TIP_OVER_RAD and tilt[-1] < 0.01
    assert np.isfinite(trace["tau"]).all()


def test_crawl_rolled_over_by_a_side_push_goes_safe_and_says_why() -> None:
    # 160 N s rolls the crawling robot onto its side. Crawling has no balance model to
    # say so; the torso's tilt from the crawling attitude does, some 40 ms after the push
    # (the body meets the ground at about 0.9 s).
    _, supervisor, events, trace = closed_loop_trace(side_push_while_crawling(800.0), 1.5)
    assert supervisor.mode is Mode.SAFE
    fault = next(e for e in events if e.kind == "fault")
    assert "crawl failed: torso tipped" in fault.message
    assert fault.data == {"from": "crawl", "to": "safe"}
    assert 0.7 < fault.t_s < 0.9
    assert np.isfinite(trace["tau"]).all() and np.isfinite(trace["estimate"]).all()


def test_balance_goes_safe_when_the_imu_falls_silent() -> None:
    # A 2 s dropout: the driver says how old the held reading is, and past
    # IMU_TIMEOUT_S balance stops, instead of driving its wheels blind (the same
    # reading frozen, not aged, is found only when it comes back: see above).
    s = balancing([{"kind": "imu_dropout", "t_s": 0.6, "duration_s": 2.0}])
    _, supervisor, events, trace = closed_loop_trace(s, 1.5)
    assert supervisor.mode is Mode.SAFE
    detected = [e for e in events if e.kind == "fault"][1]
    assert detected.message == "balance -> safe: IMU silent for 160 ms"
    assert detected.t_s == pytest.approx(0.6 + IMU_TIMEOUT_S, abs=2e-3)
    assert np.isfinite(trace["tau"]).all() and np.isfinite(trace["estimate"]).all()


def test_balance_rides_out_a_short_imu_dropout() -> None:
    s = balancing([{"kind": "imu_dropout", "t_s": 0.6, "duration_s": 0.1}])
    _, _, events, trace = closed_loop_trace(s, 2.0)
    assert (trace["mode"] == Mode.BALANCE).all() and trace["base_m"][:, 2].min() > 0.7
    assert [e.kind for e in events] == ["fault", "info"]  # injected, ended


def test_crawling_goes_on_through_an_imu_dropout_with_one_warning() -> None:
    s = Scenario.model_validate({
        "description": "IMU dropout while crawling", "duration_s": 2.0,
        "robot": {"initial": {"mode": "crawl", "pose": "crawl", "torso_height_m": 0.35}},
        "disturbances": {"faults": [{"kind": "imu_dropout", "t_s": 0.5, "duration_s": 0.5}]}})
    _, _, events, trace = closed_loop_trace(s, 1.5)
    assert (trace["mode"] == Mode.CRAWL).all()
    warnings = [e for e in events if e.kind == "warning"]
    assert len(warnings) == 1 and "IMU silent" in warnings[0].message
    assert warnings[0].t_s == pytest.approx(0.5 + IMU_TIMEOUT_S, abs=2e-3)
    assert np.ptp(trace["base_m"][400:, 2]) < 0.002  # held its posture throughout


def test_hold_brakes_the_wheels_where_they_are_through_a_push() -> None:
    # 10 N s from behind on the crawling posture: braked only by their speed, the drive
    # wheels let it roll 2 cm away; braked in place they give 4 mm and pull it back.
    s = Scenario.model_validate({
        "description": "push on the held crawling posture", "duration_s": 3.0,
        "robot": {"initial": {"mode": "hold", "pose": "crawl", "torso_height_m": 0.35}},
        "disturbances": {"pushes": [{"t_s": 1.0, "force_n": [50.0, 0.0, 0.0],
                                     "duration_s": 0.2}]}})
    _, supervisor, events, trace = closed_loop_trace(s, 3.0)
    assert supervisor.mode is Mode.HOLD and not events
    before, base = trace["base_m"][999, :2], trace["base_m"][:, :2]
    assert np.linalg.norm(base - before, axis=1).max() > 0.003  # the push moved it
    assert np.linalg.norm(base[-1] - before) < 0.002
