"""MP4 video of a run by offscreen rendering (MUJOCO_GL=egl works headless).

Made for a CPU: with no GPU, Mesa's software renderer spends most of a frame on
shadows and on multisampling the picture, which add little to reading a run, so both
are off by default (`VideoOptions.fast`), as are reflections; `benchmarks/bench_video.py`
measures what that saves. A camera that follows the robot (chase, side or top), an
overlay with the time and the mode, and a progress bar on a terminal.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from math import atan2, degrees, exp, floor
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from PIL import Image, ImageDraw, ImageFont
from tqdm import tqdm

from wheelleg.robot.tree import ROOT


@dataclass(frozen=True)
class CameraView:
    """A camera that follows the robot: it looks at the robot's CoM from a direction
    set relative to the robot's heading (the drive-wheel axle's normal)."""

    azimuth_deg: float
    """Viewing direction, counter-clockwise from the robot's forward direction seen
    from above [deg] (0: from behind, 90: from the robot's right side)."""
    elevation_deg: float
    """Viewing direction below the horizontal, negative looking down [deg]."""
    distance_m: float
    """From the CoM [m]: the 1.6 m robot fills most of a 45 degree view at 3 m."""


CAMERAS = {
    "chase": CameraView(azimuth_deg=-40.0, elevation_deg=-18.0, distance_m=3.2),
    "side": CameraView(azimuth_deg=90.0, elevation_deg=-6.0, distance_m=3.0),
    "top": CameraView(azimuth_deg=0.0, elevation_deg=-89.0, distance_m=4.5),
}
"""The `--video-camera` choices; `chase` is the default."""

HEADING_TIME_CONSTANT_S = 0.5
"""The camera turns after the robot's heading through a first-order lag [s], so that
the wobble of a balancing robot does not swing the view."""


@dataclass(frozen=True)
class VideoOptions:
    """How a run's video is made."""

    width_px: int = 640
    """Frame width [px]."""
    height_px: int = 480
    """Frame height [px]."""
    fps: float = 30.0
    """Frames per simulated second: render at video rate, not every physics step."""
    camera: str = "chase"
    """One of `CAMERAS`."""
    overlay: bool = True
    """Write the simulated time and the mode into the top left corner."""
    fast: bool = True
    """No shadows, reflections or multisampling (`False`: MuJoCo's defaults, some
    three to ten times slower on a CPU)."""
    progress: bool | None = None
    """Show a progress bar on stderr; `None`: when stderr is a terminal."""

    def __post_init__(self) -> None:
        if self.camera not in CAMERAS:
            raise ValueError(f"camera {self.camera!r}: not one of {', '.join(CAMERAS)}")
        if not (16 <= self.width_px <= 4096 and 16 <= self.height_px <= 4096):
            raise ValueError(f"size {self.width_px}x{self.height_px}: each side must be "
                             "16-4096 px")
        if not 1.0 <= self.fps <= 240.0:
            raise ValueError(f"frame rate {self.fps:g}: must be 1-240 frames/s")


def parse_size(text: str) -> tuple[int, int]:
    """'640x480' -> (640, 480); ValueError otherwise."""
    w, sep, h = text.lower().partition("x")
    if not (sep and w.isdigit() and h.isdigit()):
        raise ValueError(f"size {text!r}: expected WIDTHxHEIGHT, e.g. 640x480")
    return int(w), int(h)


class Follow:
    """Aims a camera at the robot's CoM from a `CameraView`'s direction off its heading,
    the heading followed through a lag of `HEADING_TIME_CONSTANT_S`."""

    def __init__(self, model: mujoco.MjModel, view: CameraView) -> None:
        self.view = view
        self.root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ROOT)
        self.wheels = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{s}_wheel")
                       for s in ("left", "right")]
        self._heading: float | None = None

    def aim(self, cam: mujoco.MjvCamera, data: mujoco.MjData, dt_s: float) -> None:
        """Aim `cam` at the robot in `data`, `dt_s` [s] after the last aim."""
        left, right = data.xpos[self.wheels[0]], data.xpos[self.wheels[1]]
        axle = left - right
        heading = atan2(-axle[0], axle[1])
        if self._heading is None:
            self._heading = heading
        else:
            lag = 1.0 - exp(-dt_s / HEADING_TIME_CONSTANT_S)
            turn = (heading - self._heading + np.pi) % (2 * np.pi) - np.pi
            self._heading += lag * turn
        view = self.view
        cam.lookat[:] = data.subtree_com[self.root]
        cam.distance = view.distance_m
        cam.azimuth = degrees(self._heading) + view.azimuth_deg
        cam.elevation = view.elevation_deg


class VideoRecorder:
    """Renders the run every 1/fps s of simulated time into an MP4."""

    def __init__(self, model: mujoco.MjModel, path: Path,
                 options: VideoOptions = VideoOptions(), duration_s: float | None = None) -> None:
        self.options = o = options
        # The offscreen buffer must hold the frame; this is drawing only, not physics.
        g = model.vis.global_
        g.offwidth, g.offheight = max(g.offwidth, o.width_px), max(g.offheight, o.height_px)
        if o.fast:
            model.vis.quality.offsamples = 0
        self.renderer = mujoco.Renderer(model, height=o.height_px, width=o.width_px)
        if o.fast:
            flags = self.renderer.scene.flags
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                flags[flag] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.follow = Follow(model, CAMERAS[o.camera])
        # x264's `veryfast` preset: half the encoder's CPU of its default, files as small.
        self.writer = imageio.get_writer(path, fps=o.fps, codec="libx264", quality=7,
                                         macro_block_size=8,
                                         ffmpeg_params=["-preset", "veryfast"])
        self.font = ImageFont.load_default(size=max(12, o.height_px // 28))
        show = sys.stderr.isatty() if o.progress is None else o.progress
        # Frames are due at 0, 1/fps, ... up to the end of the run inclusive.
        total = floor(duration_s * o.fps + 1e-9) + 1 if duration_s else None
        self.bar = tqdm(total=total, desc="video", unit="frame", disable=not show,
                        leave=False)
        self._next_t = 0.0
        self.frames = 0

    def _overlay(self, frame: np.ndarray, time_s: float, mode: str) -> None:
        """White text on a black box, drawn into the frame's top left corner."""
        text = f"t = {time_s:6.2f} s   {mode}"
        pad = self.font.size // 2
        _, _, right, bottom = self.font.getbbox(text)
        w = min(right + 2 * pad, frame.shape[1])
        h = min(bottom + 2 * pad, frame.shape[0])
        # Only the corner goes through PIL: a whole frame's round trip costs more.
        box = Image.new("RGB", (w, h))
        ImageDraw.Draw(box).text((pad, pad), text, font=self.font, fill=(255, 255, 255))
        frame[:h, :w] = np.asarray(box)

    def maybe_capture(self, data: mujoco.MjData, mode: str = "") -> None:
        """Render a frame if one is due at `data.time`; `mode` goes into the overlay."""
        if data.time + 1e-9 < self._next_t:
            return
        self._next_t += 1.0 / self.options.fps
        self.follow.aim(self.camera, data, 1.0 / self.options.fps)
        self.renderer.update_scene(data, camera=self.camera)
        frame = self.renderer.render()
        if self.options.overlay:
            self._overlay(frame, data.time, mode)
        self.writer.append_data(frame)
        self.frames += 1
        self.bar.update()

    def close(self) -> None:
        self.bar.close()
        self.writer.close()
        self.renderer.close()
