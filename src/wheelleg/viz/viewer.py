"""The live viewer: MuJoCo's passive viewer on a run loop, in real time, the robot in
frame (the chase camera of the videos), the mode and speeds on screen; with the
keyboard operator (`operator/teleop.py`) in the timeline's place for `wheelleg teleop`.

The loop runs in this thread, held to the robot's clock (`loop.Realtime`); the window
is redrawn at `FRAME_S` of robot time. Keys come from the viewer's thread, stamped
with the robot's time when they arrive. When the run ends the window stays open, the
robot's last state in it, until it is closed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import mujoco
import mujoco.viewer
import numpy as np

from wheelleg.control.estimator import IDX
from wheelleg.loop import Operator, Realtime, RunLoop
from wheelleg.viz.video import CAMERAS, Follow

FRAME_S = 1.0 / 60.0
"""Robot time between two redraws of the window [s]."""
LABEL_TOP_M = 1.3
"""Height of the first line of text above the robot's CoM [m] (over the head)."""
LABEL_STEP_M = 0.12
"""Between two lines [m]."""
LABEL_CHARS = 99
"""A label's longest text (MuJoCo's 100-byte label, less its terminator)."""
CLOSED_POLL_S = 0.05
"""How often the window is checked for being closed once the run has ended [s]."""


class Keyboard(Operator, Protocol):
    """An operator that takes key presses (`wheelleg.operator.teleop.Teleop`)."""

    def press(self, key: str, t_s: float) -> None:
        """A key went down at robot time `t_s` [s]; called from the viewer's thread."""


def status(loop: RunLoop, teleop: Keyboard | None) -> list[str]:
    """The lines on screen."""
    supervisor = loop.controller
    cmd = supervisor.command
    refused = supervisor.refused
    last = "none" if refused is None else \
        f"{refused[0]:.1f} s {refused[1].value!r} refused {refused[2]}"
    lines = [f"{loop.robot.time_s:.1f} s  mode {supervisor.mode.value}",
             f"commanded v {cmd.v_mps:+.2f} m/s, yaw {cmd.yaw_rate_radps:+.2f} rad/s",
             f"measured v {supervisor.estimate[IDX['v_mps']]:+.2f} m/s",
             f"last refused: {last}"]
    if teleop is not None:
        lines.append("W/S A/D drive, R/F height, K kneel C crawl T stand X safe, space stop")
    return lines


def label(scene: mujoco.MjvScene, anchor_m: np.ndarray, lines: list[str]) -> None:
    """Draw `lines` as text labels stacked above `anchor_m` [m] (the CoM) in the
    viewer's user scene: a passive viewer's `set_texts` hung on this machine (under Xvfb,
    the robot's scene), labels need only the lock already held."""
    scene.ngeom = 0
    for k, line in enumerate(lines[:scene.maxgeom]):
        geom = scene.geoms[k]
        pos = np.asarray(anchor_m) + np.array((0.0, 0.0, LABEL_TOP_M - LABEL_STEP_M * k))
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_LABEL, np.zeros(3), pos,
                            np.eye(3).ravel(), np.ones(4, dtype=np.float32))
        geom.label = line[:LABEL_CHARS]
        scene.ngeom = k + 1


def watch(loop: RunLoop, cycles: int, teleop: Keyboard | None = None,
          launch: Callable = mujoco.viewer.launch_passive, keep_open: bool = True) -> int:
    """Run `loop` for up to `cycles` cycles in the viewer (`teleop`: the keyboard drives,
    in the timeline's place); returns the cycles run. Closing the window ends the run;
    `keep_open`: the window stays open after it until closed."""
    sim = loop.robot
    key = None
    if teleop is not None:
        loop.operator = teleop

        def key(code: int) -> None:
            """A GLFW key code (printable keys are their ASCII upper case) from the
            viewer's thread, stamped with the robot's time."""
            if 32 <= code < 128:
                teleop.press(chr(code), sim.time_s)
    follow = Follow(sim.model, CAMERAS["chase"])
    with launch(sim.model, sim.data, key_callback=key, show_left_ui=False,
                show_right_ui=False) as viewer:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        next_frame = [0.0]

        def show(_loop: RunLoop) -> str | None:
            if sim.time_s + 1e-9 >= next_frame[0]:
                next_frame[0] += FRAME_S
                with viewer.lock():
                    follow.aim(viewer.cam, sim.data, FRAME_S)
                    label(viewer.user_scn, sim.data.subtree_com[follow.root],
                          status(loop, teleop))
                viewer.sync()
            return None if viewer.is_running() else "viewer closed"

        loop.after_step += [show, Realtime(sim)]
        done = loop.run(cycles)
        while keep_open and viewer.is_running():
            time.sleep(CLOSED_POLL_S)
    return done
