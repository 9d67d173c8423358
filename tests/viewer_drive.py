"""Drive the robot through the live viewer (`viz.viewer.watch`) in a real window, the
keys given through the callback the viewer's window is handed (from another thread:
the test's keyboard); prints what happened as JSON. Run under a display (Xvfb) by
tests/test_teleop.py."""

from __future__ import annotations

import json
import os
import threading
import time

from wheelleg.control.estimator import IDX
from wheelleg.eval.runner import prepare
from wheelleg.operator.teleop import Teleop
from wheelleg.scenarios.schema import Scenario
from wheelleg.viz.viewer import Window, watch

scenario = Scenario.model_validate({
    "description": "viewer test", "duration_s": 3.0,
    "robot": {"initial": {"mode": "balance", "pose": "stand", "com_height_m": 0.72}}})
loop = prepare(scenario)
sim = loop.robot
handed = {}


def launch(*args, **kwargs):
    handed["key"] = kwargs["key_callback"]
    handed["viewer"] = Window(*args, **kwargs)
    return handed["viewer"]


trace = []
loop.after_command.append(lambda lp: trace.append(
    (lp.robot.time_s, lp.controller.command.v_mps, float(lp.controller.estimate[IDX["v_mps"]]))))


def keyboard() -> None:
    """C at 0.3 s, W held from 0.5 s to 1.5 s of robot time (a press each 0.2 s, as
    auto-repeat), then Q."""
    while "key" not in handed:
        time.sleep(0.01)
    while sim.time_s < 0.3:
        time.sleep(0.001)
    handed["key"](ord("C"))  # crawl from balancing: refused (kneel first)
    for t in (0.5, 0.7, 0.9, 1.1, 1.3, 1.5):
        while sim.time_s < t:
            time.sleep(0.001)
        handed["key"](ord("W"))
    handed["key"](ord("Q"))  # not a key of the map: ignored


threading.Thread(target=keyboard, daemon=True).start()
t0 = time.perf_counter()
done = watch(loop, round(scenario.duration_s / sim.dt_s), Teleop(), launch=launch,
             keep_open=False)
wall = time.perf_counter() - t0
print(json.dumps({"done": done, "wall_s": wall, "trace": trace[::10],
                  "frames": handed["viewer"].frames, "labels": handed["viewer"].lines}),
      flush=True)
# GLFW's teardown at interpreter exit segfaults at times under Xvfb here (after the
# window has closed and everything is written): leave without it.
os._exit(0)
