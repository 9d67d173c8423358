"""The live viewer: a window on a run loop, in real time, the robot in frame (the chase
camera of the videos), the mode and speeds on screen; with the keyboard operator
(`operator/teleop.py`) in the timeline's place for `wheelleg teleop`.

One thread does everything, so that drawing can never slow the physics: the loop steps
the physics to the wall clock (`loop.Realtime`, never owing more than `MAX_LAG_S`), and
a frame is drawn (`Window.draw`) at most every `FRAME_S` of wall time while the loop
keeps up with the wall clock; behind it, only as many frames as take `FRAME_BUDGET` of
the wall time (each frame's cost measured as it goes): on a host that cannot keep up,
frames are skipped, not the physics slowed. (MuJoCo's passive viewer draws in a thread
of its own, as fast as it can: on a host without a GPU, where Mesa's software renderer
spends some 45 ms of CPU on a frame, that thread took a core from the physics: 0.2x
real time against 0.7x without it.)
Keys are read once a cycle and handed to the operator stamped with the robot's time,
so a press is acted on at the next control cycle. When the run ends the window stays
open, the robot's last state in it, until it is closed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import glfw
import mujoco
import numpy as np

from wheelleg.control.estimator import IDX
from wheelleg.loop import Operator, Realtime, RunLoop
from wheelleg.viz.video import CAMERAS, Follow

FRAME_S = 1.0 / 60.0
"""Least wall time between two frames [s]: a 60 Hz display."""
FRAME_BUDGET = 0.2
"""Share of the wall time the frames may take while the loop is behind the wall clock
[-]: a frame of 90 ms (software rendering on a loaded host) comes every 0.45 s, and the
physics keeps four fifths of the time it would have without a window."""
MAX_LAG_S = 0.25
"""Most the robot's clock may fall behind the wall clock before the lag is let go [s]:
after a stall, a quarter second made up at the loop's full speed, not a burst of many."""
WINDOW_PX = (960, 640)
"""Window width and height [px]."""
CLOSED_POLL_S = 1.0 / 30.0
"""How often the window is redrawn and checked for being closed once the run has ended
[s]."""


class Keyboard(Operator, Protocol):
    """An operator that takes key presses (`wheelleg.operator.teleop.Teleop`)."""

    def press(self, key: str, t_s: float) -> None:
        """A key went down at robot time `t_s` [s]."""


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


class Window:
    """A GLFW window drawing a model's data from the calling thread: `draw` renders one
    frame with `lines` of text over it, `poll` hands the keys pressed since the last
    call to `key_callback` (a GLFW key code: printable keys are their ASCII upper case).
    Shadows and reflections are left out (the video's lean drawing, `viz.video`: on a
    host without a GPU they cost most of a frame)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData,
                 key_callback: Callable[[int], None] | None = None,
                 title: str = "wheelleg") -> None:
        if not glfw.init():
            raise RuntimeError("the viewer needs a display (GLFW could not start)")
        glfw.window_hint(glfw.SAMPLES, 0)
        self.window = glfw.create_window(*WINDOW_PX, title, None, None)
        if not self.window:
            glfw.terminate()
            raise RuntimeError("the viewer needs a display (no window could be opened)")
        glfw.make_context_current(self.window)
        glfw.swap_interval(0)  # the loop paces the frames, not the display
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.opt = mujoco.MjvOption()
        self.scn = mujoco.MjvScene(model, maxgeom=10000)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            self.scn.flags[flag] = 0
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        self.lines: list[str] = []
        """The text drawn over the next frames."""
        self.frames = 0
        """Frames drawn so far."""
        self._keys: list[int] = []
        self._on_key = key_callback

        def key(_window, code: int, _scancode: int, action: int, _mods: int) -> None:
            if action in (glfw.PRESS, glfw.REPEAT):
                self._keys.append(code)

        glfw.set_key_callback(self.window, key)

    def is_running(self) -> bool:
        """The window is open."""
        return not glfw.window_should_close(self.window)

    def poll(self) -> None:
        """Take the window's events, and hand on the keys pressed."""
        glfw.poll_events()
        if self._keys:
            keys, self._keys = self._keys, []
            if self._on_key is not None:
                for code in keys:
                    self._on_key(code)

    def draw(self) -> None:
        """Render the data as it is now, with `lines` over it."""
        width, height = glfw.get_framebuffer_size(self.window)
        viewport = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjv_updateScene(self.model, self.data, self.opt, None, self.cam,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scn)
        mujoco.mjr_render(viewport, self.scn, self.context)
        if self.lines:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                               viewport, "\n".join(self.lines), "", self.context)
        glfw.swap_buffers(self.window)
        self.frames += 1

    def close(self) -> None:
        glfw.destroy_window(self.window)
        glfw.terminate()

    def __enter__(self) -> Window:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def watch(loop: RunLoop, cycles: int, teleop: Keyboard | None = None,
          launch: Callable[..., Window] = Window, keep_open: bool = True) -> int:
    """Run `loop` for up to `cycles` cycles in the viewer (`teleop`: the keyboard drives,
    in the timeline's place); returns the cycles run. Closing the window ends the run;
    `keep_open`: the window stays open after it until closed."""
    sim = loop.robot
    key = None
    if teleop is not None:
        loop.operator = teleop

        def key(code: int) -> None:
            """A GLFW key code, stamped with the robot's time."""
            if 32 <= code < 128:
                teleop.press(chr(code), sim.time_s)
    follow = Follow(sim.model, CAMERAS["chase"])
    realtime = Realtime(sim, MAX_LAG_S)
    with launch(sim.model, sim.data, key_callback=key) as viewer:
        clock = time.perf_counter
        last = {"wall": -np.inf, "robot": sim.time_s, "cost": 0.0}

        def frame() -> None:
            t0 = clock()
            follow.aim(viewer.cam, sim.data, sim.time_s - last["robot"])
            viewer.lines = status(loop, teleop)
            viewer.draw()
            last["wall"], last["robot"] = clock(), sim.time_s
            last["cost"] = last["wall"] - t0

        def show(_loop: RunLoop) -> str | None:
            viewer.poll()
            since = clock() - last["wall"]
            keeping_up = realtime.behind_s() <= FRAME_S
            if since >= max(FRAME_S, 0.0 if keeping_up else last["cost"] / FRAME_BUDGET):
                frame()
                if not viewer.is_running():
                    return "viewer closed"
            return None

        loop.after_step += [show, realtime]
        done = loop.run(cycles)
        while keep_open and viewer.is_running():
            viewer.poll()
            frame()
            time.sleep(CLOSED_POLL_S)
    return done
