"""Offscreen videos of a run with MuJoCo's renderer, and the interactive viewer.

Rendering needs an OpenGL platform: on a machine with no display mptc selects EGL
(``MUJOCO_GL=egl``, through Mesa's software renderer: Debian packages ``libegl1`` and
``libegl-mesa0``) unless ``MUJOCO_GL`` is set; ``MUJOCO_GL=osmesa`` works after installing
Debian's ``libosmesa6``. The variable must be set before ``mujoco`` is first imported,
which the ``mptc`` command does at its start (:func:`select_offscreen_gl`; ``import mptc``
changes no environment variable). Videos are H.264 MP4 files written with PyAV (``av``).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from mptc.errors import ConfigurationError
from mptc.extras import needs


def select_offscreen_gl() -> None:
    """Select EGL for MuJoCo's renderer when there is no display and ``MUJOCO_GL`` is not
    set (MuJoCo reads it when it is first imported: call this before)."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"


class VideoRecorder:
    """Render frames of a MuJoCo model at ``fps`` (simulated time) into an MP4 file.

    ``model``/``data``: the MuJoCo model and data to render (for Pinocchio runs, a MuJoCo
    model built from the same robot whose state is set from the log); ``track_body``: the
    body id the camera follows. Call :meth:`capture` every tick; it renders only when a
    new frame is due. The frame shows the time and a caption (e.g. a metric).
    """

    def __init__(
        self,
        model: Any,
        data: object,
        path: str | Path,
        *,
        fps: int = 30,
        size: tuple[int, int] = (480, 360),
        track_body: int = 0,
        distance: float = 3.0,
        title: str = "",
        lookat: np.ndarray | None = None,
    ) -> None:
        with needs("video"):  # all three before the file is opened
            import av
            import mujoco
            from PIL import Image  # noqa: F401
        self.path = Path(path)
        if self.path.suffix.lower() != ".mp4":
            raise ConfigurationError(f"the video file must end in .mp4, got {self.path}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        w, h = size
        model.vis.headlight.ambient[:] = 0.45  # brighter than MuJoCo's default, no textures
        model.vis.headlight.diffuse[:] = 0.6
        try:
            self.renderer = mujoco.Renderer(model, h, w)
        except Exception as exc:
            raise ConfigurationError(
                f"cannot render offscreen ({exc}); on a machine without display install Debian's "
                "libegl1 and libegl-mesa0 (MUJOCO_GL=egl) or libosmesa6 (MUJOCO_GL=osmesa) and "
                "set MUJOCO_GL before Python starts"
            ) from None
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        if lookat is None:  # follow a (floating) body
            self.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            self.cam.trackbodyid = track_body
        else:  # a fixed point, e.g. the middle of a fixed-base arm or leg
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            self.cam.lookat[:] = lookat
        self.cam.distance, self.cam.elevation, self.cam.azimuth = distance, -15.0, 135.0
        self.fps, self.title = int(fps), title
        self._next = 0.0
        self._container = av.open(str(self.path), mode="w")
        self._stream = self._container.add_stream("libx264", rate=self.fps)
        self._stream.width, self._stream.height = w, h
        self._stream.pix_fmt = "yuv420p"
        self.frames = 0
        self.last_frame: np.ndarray | None = None

    def due(self, t: float) -> bool:
        """A frame is due at simulated time ``t`` [s]."""
        return t + 1e-9 >= self._next

    def capture(self, t: float, caption: str = "", markers: list | None = None) -> None:
        """Render a frame if one is due at simulated time ``t`` [s], with ``markers``
        (:class:`mptc.view.overlay.Marker`: targets, CoM, forces ...) drawn into the scene."""
        if not self.due(t):
            return
        with needs("video"):
            import av
            from PIL import Image, ImageDraw

        self._next += 1.0 / self.fps
        img = Image.fromarray(self._render(markers or []))
        draw = ImageDraw.Draw(img)
        draw.text((8, 6), f"{self.title}  t = {t:5.2f} s", fill=(255, 255, 255))
        if caption:
            draw.text((8, 20), caption, fill=(255, 255, 0))
        frame = np.asarray(img)
        self.last_frame = frame
        for packet in self._stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
            self._container.mux(packet)
        self.frames += 1

    def _render(self, markers: list) -> np.ndarray:
        """The frame (h, w, 3) with ``markers`` drawn over the robot: a CoM or a force arrow
        inside a leg shows. Three renders: the scene, the empty scene (background) and the
        markers alone; where the markers alone differ from the background they replace the
        scene's pixels."""
        r = self.renderer
        r.update_scene(self.data, self.cam)
        frame = r.render().copy()
        if not markers:
            return frame
        from mptc.view.overlay import draw

        r.scene.ngeom = 0  # the robot, the floor: gone; lights and camera kept
        background = r.render().copy()
        draw(r.scene, markers)
        alone = r.render()
        mask = np.any(alone != background, axis=2)
        frame[mask] = alone[mask]
        return frame

    def close(self) -> Path:
        """Flush and close the file; returns its path."""
        for packet in self._stream.encode():
            self._container.mux(packet)
        self._container.close()
        self.renderer.close()
        return self.path


def open_viewer(model: Any, data: Any) -> Any:
    """MuJoCo's interactive viewer (passive: the run drives it); needs a display."""
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ConfigurationError(
            "--view needs a display (DISPLAY is not set); on a machine without one use "
            "--video out.mp4 to render the run offscreen"
        )
    with needs("sim"):
        import mujoco.viewer

    return mujoco.viewer.launch_passive(model, data)
