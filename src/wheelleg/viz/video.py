"""MP4 video of a run by offscreen rendering (MUJOCO_GL=egl works headless)."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import mujoco

FPS = 30
"""Frames per second: render at video rate, not every physics step."""


class VideoRecorder:
    """Renders the chase camera every 1/FPS s of simulated time into an MP4."""

    def __init__(self, model: mujoco.MjModel, path: Path, width: int = 640,
                 height: int = 480) -> None:
        self.renderer = mujoco.Renderer(model, height=height, width=width)
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "chase")
        self.writer = imageio.get_writer(path, fps=FPS, codec="libx264", quality=7,
                                         macro_block_size=8)
        self._next_t = 0.0

    def maybe_capture(self, data: mujoco.MjData) -> None:
        if data.time + 1e-9 < self._next_t:
            return
        self._next_t += 1.0 / FPS
        self.renderer.update_scene(data, camera=self.camera)
        self.writer.append_data(self.renderer.render())

    def close(self) -> None:
        self.writer.close()
        self.renderer.close()
