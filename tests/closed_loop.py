"""The tests' one way to run a scenario in closed loop without a run folder: the run
loop of `wheelleg run` (`eval.runner.prepare`), with the telemetry and any trace hooks
plugged in."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from wheelleg.control.estimator import Estimator, EstimatorConfig
from wheelleg.control.events import EventList
from wheelleg.control.types import Command, Controller, Mode, Observation, OperatorCommand
from wheelleg.eval.runner import prepare
from wheelleg.eval.telemetry import TelemetryWriter, read_telemetry
from wheelleg.loop import Hook, RunLoop
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import N_ACTUATED
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.simulation import Simulation


def closed_loop(scenario: Scenario, seconds: float | None = None,
                telemetry: Path | None = None, after_step: tuple[Hook, ...] = (),
                after_command: tuple[Hook, ...] = (), engine: str = "mujoco"
                ) -> tuple[RunLoop, dict[str, np.ndarray] | None]:
    """Run `scenario` for `seconds` (its duration when None) on the physics `engine`,
    writing the telemetry to `telemetry` when given, with the given hooks
    (`after_command` ones after the telemetry's); the loop (its robot, supervisor and
    `EventList` of events) and the telemetry read back. The loop must not stop early."""
    loop = prepare(scenario, events=EventList(), engine=engine)
    writer = None
    if telemetry is not None:
        writer = TelemetryWriter(telemetry, loop.robot.truth())
        loop.after_command.append(writer.capture)
    loop.after_command += after_command
    loop.after_step += after_step
    cycles = round((scenario.duration_s if seconds is None else seconds) / loop.robot.dt_s)
    assert loop.run(cycles) == cycles, loop.events
    if writer is None:
        return loop, None
    writer.close()
    return loop, read_telemetry(telemetry)


class OneController:
    """A single mode controller in the supervisor's place, for the loop and the
    telemetry: started on its first cycle, its estimator updated before it and told the
    command after it, as the supervisor does."""

    def __init__(self, controller: Controller, mode: Mode, estimator: Estimator) -> None:
        self.controller, self.mode, self._estimator = controller, mode, estimator
        self._started = False

    @property
    def estimate(self) -> np.ndarray:
        return self._estimator.x

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        est = self._estimator
        est.update(observation)
        if not self._started:
            self._started = True
            self.controller.start(observation)
        cmd = self.controller.step(observation, command)
        est.sent(cmd, observation)
        est.balancing = getattr(self.controller, "balancing", False)
        return cmd


class Still:
    """An operator who asks for nothing."""

    def at(self, t_s: float) -> OperatorCommand:
        return OperatorCommand()


def one_controller_loop(tmp_path: Path, scenario: dict, q0: np.ndarray, pitch0: float,
                        make: Callable[[Estimator], Controller], mode: Mode,
                        duration_s: float) -> tuple[dict[str, np.ndarray], Controller, Scenario]:
    """One controller, made by `make` on its own estimator, driving the robot placed in
    `q0` with its torso at `pitch0` [rad] in the world of `scenario`; the telemetry, the
    controller and the scenario."""
    scenario = Scenario.model_validate({"description": "test", "duration_s": duration_s,
                                        **scenario})
    sim = Simulation(scenario)
    sim.place(q0, pitch0)
    latency_s = scenario.sensors.command_latency_ms * 1e-3
    estimator = Estimator(Dynamics(), EstimatorConfig(command_latency_s=latency_s),
                          start_pitch_rad=pitch0)
    ctl = make(estimator)
    writer = TelemetryWriter(tmp_path / "telemetry.parquet", sim.truth())
    loop = RunLoop(sim, OneController(ctl, mode, estimator), Still(), sim.events,
                   after_command=[writer.capture])
    cycles = round(duration_s / sim.dt_s)
    assert loop.run(cycles) == cycles
    writer.close()
    return read_telemetry(tmp_path / "telemetry.parquet"), ctl, scenario


class Fixed:
    """An open-loop controller: the same command every cycle."""

    def __init__(self, command: Command | None = None) -> None:
        self.command = Command() if command is None else command

    def step(self, observation: Observation, command: OperatorCommand) -> Command:
        return self.command


def open_loop(sim: Simulation, cycles: int, command: Command | None = None,
              after_command: tuple[Hook, ...] = (), after_step: tuple[Hook, ...] = ()
              ) -> RunLoop:
    """`cycles` of the run loop on `sim` with one fixed command (zero torque when None),
    the hooks plugged in; the loop must not stop early."""
    loop = RunLoop(sim, Fixed(command), Still(), sim.events, after_command, after_step)
    assert loop.run(cycles) == cycles
    return loop


def still_observation(q: np.ndarray, pitch_rad: float, t_s: float = 0.0,
                      pitch_rate_radps: float = 0.0) -> Observation:
    """What the robot in posture `q` with its torso pitched `pitch_rad` reads: gravity's
    reaction in the torso frame, and the pitch rate."""
    up = np.array([-np.sin(pitch_rad), 0.0, np.cos(pitch_rad)])
    return Observation(time_s=t_s, imu_gyro_radps=np.array([0.0, pitch_rate_radps, 0.0]),
                       imu_accel_mps2=9.81 * up, q=np.asarray(q, dtype=float),
                       dq=np.zeros(N_ACTUATED), ankle_force_n=np.zeros((2, 3)),
                       ankle_torque_nm=np.zeros((2, 3)))


def scissor_rate(tel: dict[str, np.ndarray]) -> np.ndarray:
    """The axle's true yaw rate against the torso's [rad/s] in a run's telemetry: the
    legs scissoring (`wheelleg.models.scissor_yaw`)."""
    torso = np.gradient(np.unwrap(tel["torso_yaw_rad"]), tel["time_s"])
    return tel["yaw_rate_radps"] - torso
