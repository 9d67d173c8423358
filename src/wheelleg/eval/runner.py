"""Runs a scenario and writes its run folder (the artifact contract of DESIGN.md)."""

from __future__ import annotations

import json
import os
import shutil
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass
from math import radians
from pathlib import Path
from typing import Any

import numpy as np

from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.eval.catalogue import requests_of, scenario_metrics
from wheelleg.eval.drive_metrics import drive_metrics, rated_torques
from wheelleg.eval.metrics import generic_metrics, static_support
from wheelleg.eval.records import SCENARIO_FILE
from wheelleg.eval.scenario_supervisor import start_posture, supervisor
from wheelleg.eval.standup_metrics import liftoff_times
from wheelleg.eval.telemetry import TelemetryWriter
from wheelleg.loop import Progress, Realtime, RunLoop, stop_on_signals
from wheelleg.models.kneel import stable_region
from wheelleg.operator.timeline import Timeline
from wheelleg.planning.crawl_path import crawl_path
from wheelleg.scenarios.loader import scenario_yaml
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.engines import make_robot
from wheelleg.sim.truth import true_params
from wheelleg.viz.video import VideoOptions, VideoRecorder

ARTIFACTS = ("metrics.json", "scenario.yaml", "telemetry.parquet", "events.jsonl", "plots",
             "video.mp4", "telemetry.rrd", "telemetry.mcap", "replay.json")
"""What a run (or `wheelleg export` or `wheelleg replay` from it) writes into its folder."""


@dataclass
class RunResult:
    """What a run ended with."""

    out_dir: Path
    metrics: dict[str, Any]

    @property
    def exit_code(self) -> int:
        """0 completed and every expectation held, 1 otherwise."""
        return 0 if self.metrics["completed"] and self.metrics["success"] else 1


class EventLog:
    """events.jsonl, the run's event sink: one JSON object per line, flushed as written."""

    def __init__(self, path: Path) -> None:
        self._f = path.open("w", encoding="utf-8")

    def emit(self, event: Event) -> None:
        row = asdict(event)
        # To the microsecond: MuJoCo's clock sums 1 ms steps and gathers rounding noise.
        row["t_s"] = round(row["t_s"], 6)
        self._f.write(json.dumps(row) + "\n")
        self._f.flush()

    def close(self) -> None:
        self._f.close()


def _finite(obj: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.bool_ | np.integer):
        return obj.item()
    return obj


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(_finite(obj), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


Drive = Callable[[RunLoop, int], int]
"""Runs a prepared loop for up to so many cycles, returns how many it ran (`RunLoop.run`,
or a viewer with the operator at the keyboard in its place: `wheelleg teleop`)."""


def run_scenario(scenario: Scenario, out_dir: Path, seed: int | None = None,
                 video: bool | VideoOptions = False, realtime: bool = False,
                 plots: bool = True, progress: bool | None = None,
                 engine: str = "mujoco", telemetry: bool = True,
                 drive: Drive | None = None) -> RunResult:
    """Simulate `scenario` on the physics `engine` (`sim.engines.ENGINES`), write the
    run folder `out_dir`, return the metrics. `video`: also render video.mp4 (`True`:
    with the default `VideoOptions`; MuJoCo only). `progress`: show the run's progress
    on stderr (`loop.Progress`); None: when stderr is a terminal. `telemetry`: False
    writes telemetry.parquet only when the run fails (a campaign's trials: the metrics
    come from the telemetry in memory). `drive`: how the loop is run (None:
    `RunLoop.run`)."""
    if video and engine != "mujoco":
        raise ValueError("--video: rendered by MuJoCo, so with --engine mujoco only")
    seed = scenario.seed if seed is None else seed
    out_dir.mkdir(parents=True, exist_ok=True)
    # A run folder holds one run: what an earlier run left there would mix in.
    for name in ARTIFACTS:
        old = out_dir / name
        if old.is_dir():
            shutil.rmtree(old)
        elif old.exists():
            old.unlink()
    # The scenario as run, every key resolved: what `wheelleg replay` rebuilds it from.
    (out_dir / SCENARIO_FILE).write_text(scenario_yaml(scenario), encoding="utf-8")
    events = EventLog(out_dir / "events.jsonl")
    wall0 = time.perf_counter()
    metrics: dict[str, Any] = {"scenario": scenario.name, "seed": seed, "engine": engine,
                               "completed": False, "success": False}
    tel: dict[str, np.ndarray] = {}
    try:
        tel, out = _simulate(scenario, out_dir, seed, events, video, realtime, progress,
                             engine, telemetry, drive or RunLoop.run)
        metrics.update(out)
    except Exception as exc:  # a bug must still leave a complete run folder
        events.emit(Event(0.0, "fault", f"run aborted: {type(exc).__name__}: {exc}",
                           {"traceback": traceback.format_exc()}))
        metrics["error"] = f"{type(exc).__name__}: {exc}"
    finally:
        events.close()
    metrics["wall_time_s"] = time.perf_counter() - wall0
    if metrics.get("sim_time_s"):
        metrics["realtime_factor"] = metrics["sim_time_s"] / metrics["wall_time_s"]
    _write_json(out_dir / "metrics.json", metrics)
    if plots and tel and "error" not in metrics:
        write_plots(tel, out_dir / "plots", scenario)
    return RunResult(out_dir, metrics)


def write_plots(tel: dict[str, np.ndarray], out: Path, scenario: Scenario) -> None:
    """The run's figures, with what only evaluation knows: the true robot's kneeling
    stable region, the support margin over the statically stable phases, and the
    stand-up's (Figure 18) with the lift-offs the controller logged."""
    # Imported here: matplotlib is a fifth of the imports of a run without plots.
    from wheelleg.viz.plots import plot_run, plot_support_margin
    from wheelleg.viz.standup_plots import plot_standup

    requests = requests_of(scenario)
    region = stable_region(true_params(scenario)) if "kneel" in requests else None
    path = crawl_path(scenario)
    plot_run(tel, out, scenario, region, rated_torques(tel, scenario),
             None if path is None else path.points_m)
    t, margins = static_support(tel, placed_kneeling=scenario.robot.initial.pose == "kneel")
    if margins.size:
        plot_support_margin(tel["time_s"], t, margins, out / "support_margin.png",
                            scenario.name)
    events = out.parent / "events.jsonl"
    if "stand" in requests and events.exists():
        plot_standup(tel, liftoff_times(events), out, f"{scenario.name}: {scenario.description}")


def prepare(scenario: Scenario, seed: int | None = None,
            events: EventSink | None = None, engine: str = "mujoco") -> RunLoop:
    """The run loop of `scenario`: the robot simulated on `engine` placed in its starting
    pose, its supervisor and operator, all writing their events into `events` (kept in
    memory when None), with no hooks yet."""
    events = EventList() if events is None else events
    sim = make_robot(engine, scenario, seed, events)
    init = scenario.robot.initial
    q0, pitch0 = start = start_posture(scenario)
    sim.place(q0, pitch0 + radians(init.pitch_deg), init.x_m, init.y_m, radians(init.yaw_deg))
    return RunLoop(sim, supervisor(scenario, events, start),
                   Timeline(scenario.operator.timeline), events)


def _simulate(scenario: Scenario, out_dir: Path, seed: int, events: EventLog,
              video: bool | VideoOptions, realtime: bool, progress: bool | None,
              engine: str, stream: bool, drive: Drive) -> tuple[dict[str, np.ndarray],
                                                                dict[str, Any]]:
    """The telemetry's columns and the metrics of the run. Not `stream`ing, the
    telemetry is written only if the run fails (or raises)."""
    loop = prepare(scenario, seed, events, engine)
    telemetry = TelemetryWriter(out_dir / "telemetry.parquet", loop.robot.truth(), stream)
    success = False
    try:
        tel, out = _run(scenario, out_dir, loop, telemetry, video, realtime, progress, drive)
        success = out["success"]
    finally:
        telemetry.close()
        if not success:
            telemetry.write()
    return tel, out


def _run(scenario: Scenario, out_dir: Path, loop: RunLoop, telemetry: TelemetryWriter,
         video: bool | VideoOptions, realtime: bool, progress: bool | None, drive: Drive
         ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    sim = loop.robot
    loop.after_command.append(telemetry.capture)
    # Before the video's bar, so that it is the top line of the two.
    shown = Progress(scenario.duration_s, show=progress)
    loop.after_step.append(shown)
    recorder = None
    if video:
        options = video if isinstance(video, VideoOptions) else VideoOptions()
        recorder = VideoRecorder(sim.model, out_dir / "video.mp4", options, scenario.duration_s)
        loop.after_step.append(
            lambda lp: recorder.maybe_capture(sim.data, lp.controller.mode.value))
    if realtime:
        loop.after_step.append(Realtime(sim))
    n_steps = round(scenario.duration_s / sim.dt_s)
    try:
        with stop_on_signals() as stop:
            loop.after_step.append(stop)
            done = drive(loop, n_steps)
    finally:
        shown.close()
    if recorder is not None:
        recorder.close()
    telemetry.close()
    tel = telemetry.columns()
    out = generic_metrics(tel, placed_kneeling=scenario.robot.initial.pose == "kneel")
    out.update(drive_metrics(tel, scenario))
    out.update(scenario_metrics(tel, scenario, out_dir / "events.jsonl"))
    cycles_us = loop.cycle_ns / 1e3
    out.update({
        "completed": done == n_steps,
        "sim_time_s": float(done * sim.dt_s),
        "control_cycle_us": {"p50": float(np.percentile(cycles_us, 50)),
                             "p99": float(np.percentile(cycles_us, 99)),
                             "max": float(cycles_us.max())},
    })
    checks = []
    for e in scenario.expectations:
        value = out.get(e.metric)
        checks.append({"name": e.name, "metric": e.metric, "value": value, "bound": e.bound,
                       "ok": e.check(value)})
    out["expectations"] = checks
    out["success"] = out["completed"] and all(c["ok"] for c in checks)
    return tel, out
