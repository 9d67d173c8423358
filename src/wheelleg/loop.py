"""The run loop: operator -> supervisor -> robot -> telemetry -> events, once a period.

Everything that drives the robot goes through this one loop: `wheelleg run` and the
campaigns (`eval/runner.py`), the viewer, the benchmarks and the tests. What differs
between them is plugged in as per-cycle hooks, not written into copies of the loop:

- `after_command` hooks run once the command is applied and before the period passes,
  so they see the state at the cycle's time with the estimate made from it and the
  torque applied from it (the telemetry row);
- `after_step` hooks run once the period has passed (a video frame, real-time pacing,
  the progress line, the viewer's sync); one that returns a reason (a string) stops the run, and the
  reason goes to the events as a warning (a signal, a closed viewer).

Each hook is called with the loop, whose `observation`, `operator_command` and
`command` are this cycle's. Events go straight into the one sink every producer
writes into; a robot that cannot go on (`RobotStopped`) ends the run with a fault.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Protocol, TextIO

import numpy as np
from tqdm import tqdm

from wheelleg.control.events import Event, EventSink
from wheelleg.control.types import Command, Controller, Observation, OperatorCommand
from wheelleg.interface import Robot, RobotStopped

Hook = Callable[["RunLoop"], "str | None"]
"""A per-cycle hook: called with the loop; an `after_step` hook's string stops the run."""


class Operator(Protocol):
    """Whoever gives the setpoints and requests: a scripted timeline, teleop, autonomy."""

    def at(self, t_s: float) -> OperatorCommand: ...


class RunLoop:
    """Drives `robot` with `controller` on the commands of `operator`."""

    def __init__(self, robot: Robot, controller: Controller, operator: Operator,
                 events: EventSink, after_command: Sequence[Hook] = (),
                 after_step: Sequence[Hook] = ()) -> None:
        self.robot = robot
        self.controller = controller
        self.operator = operator
        self.events = events
        self.after_command = list(after_command)
        self.after_step = list(after_step)
        self.observation: Observation | None = None
        """This cycle's observation."""
        self.operator_command: OperatorCommand | None = None
        """This cycle's operator command."""
        self.command: Command | None = None
        """This cycle's command to the drives."""
        self.cycle_ns = np.zeros(0, dtype=np.int64)
        """Time the controller took in each cycle of the last `run` [ns]."""

    def run(self, cycles: int) -> int:
        """Run up to `cycles` control cycles; returns how many were done (fewer when the
        robot stopped or a hook stopped the run)."""
        robot, controller, operator = self.robot, self.controller, self.operator
        after_command, after_step = self.after_command, self.after_step
        clock = time.perf_counter_ns
        self.cycle_ns = timing = np.zeros(cycles, dtype=np.int64)
        for k in range(cycles):
            obs = self.observation = robot.observe()
            op = self.operator_command = operator.at(obs.time_s)
            t0 = clock()
            cmd = self.command = controller.step(obs, op)
            timing[k] = clock() - t0
            robot.apply(cmd)
            for hook in after_command:
                hook(self)
            try:
                robot.step()
            except RobotStopped as stop:
                self.events.emit(Event(robot.time_s, "fault", str(stop)))
                self.cycle_ns = timing[:k + 1]
                return k + 1
            for hook in after_step:
                reason = hook(self)
                if reason:
                    self.events.emit(Event(robot.time_s, "warning", reason))
                    self.cycle_ns = timing[:k + 1]
                    return k + 1
        return cycles


class Realtime:
    """An `after_step` hook that holds the loop to the robot's clock (a simulation
    would run faster than real time). A loop that falls behind runs as fast as it can
    to catch up, but never owes more than `max_lag_s` [s] (inf: all of it): a longer
    stall (a slow frame, a host busy with other jobs) is let go, not made up in a burst."""

    def __init__(self, robot: Robot, max_lag_s: float = float("inf")) -> None:
        self.robot = robot
        self.max_lag_s = max_lag_s
        self._t0 = time.perf_counter() - robot.time_s

    def behind_s(self) -> float:
        """How far the robot's clock is behind the wall clock now [s] (< 0: ahead)."""
        return time.perf_counter() - self._t0 - self.robot.time_s

    def __call__(self, loop: RunLoop) -> None:
        behind = self.behind_s()
        if behind < 0:
            time.sleep(-behind)
        elif behind > self.max_lag_s:
            self._t0 += behind - self.max_lag_s


class Progress:
    """An `after_step` hook that shows a run's progress on a terminal: simulated time
    against the run's `duration_s` [s], the real-time factor, and the controller's mode
    (its `mode`, when it has one). It shows only when `stream` (default stderr) is a
    terminal, unless `show` says otherwise, and only once the run has lasted `delay_s`
    [s] of wall time: a short run, or one whose output goes to a file or a pipe, stays
    quiet. Updated every `every_s` [s] of simulated time, so it costs the loop one
    comparison a cycle. Made before a video's progress bar, it is the top one of the
    two (tqdm stacks its bars); `close` clears it."""

    def __init__(self, duration_s: float, stream: TextIO | None = None,
                 show: bool | None = None, delay_s: float = 1.0, every_s: float = 0.1) -> None:
        stream = sys.stderr if stream is None else stream
        show = stream.isatty() if show is None else show
        self.every_s = every_s
        self.bar = tqdm(total=round(duration_s, 3), desc="run", unit="s", file=stream,
                        disable=not show, delay=delay_s, leave=False, dynamic_ncols=True,
                        mininterval=0.0,  # the hook throttles by simulated time itself
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s "
                                   "simulated [{elapsed}<{remaining}{postfix}]")
        self._next_s = every_s
        self._wall0 = time.perf_counter()
        self._t0: float | None = None

    def __call__(self, loop: RunLoop) -> None:
        t = loop.robot.time_s
        if self._t0 is None:
            self._t0 = t - loop.robot.dt_s
        if t < self._next_s - 0.5 * loop.robot.dt_s:  # summed steps drift by ulps
            return
        self._next_s = t + self.every_s
        wall = time.perf_counter() - self._wall0
        mode = getattr(loop.controller, "mode", None)
        text = f"{(t - self._t0) / wall:.2f}x real time" if wall > 0 else ""
        if mode is not None:
            text += f", {getattr(mode, 'value', mode)}"
        self.bar.set_postfix_str(text, refresh=False)
        self.bar.update(round(t, 3) - self.bar.n)

    def close(self) -> None:
        """Clear the progress line."""
        self.bar.close()


@contextmanager
def stop_on_signals() -> Iterator[Hook]:
    """An `after_step` hook that ends the run cleanly on SIGINT or SIGTERM (the run is
    then `completed: false`), with the handlers in place while the context lasts."""
    caught: list[str] = []

    def handler(signum, _frame) -> None:
        caught.append(signal.Signals(signum).name)

    def hook(loop: RunLoop) -> str | None:
        return f"stopped by {caught[0]}" if caught else None

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield hook
    finally:
        for s, h in old.items():
            signal.signal(s, h)
