"""Render a frame of a PyBullet world through a :class:`CameraModel` (TinyRenderer).

Lighting is flat (ambient 1, no diffuse, specular or shadow) so every surface keeps
its exact URDF colour; that makes colour segmentation exact and costs nothing.

TinyRenderer's time grows with the pixels asked for, drawn or not (~35 ns a pixel
here). A frame is background except where a shape lands, so the renderer asks only
for the windows that hold the shapes (:mod:`.scene`, :mod:`.windows`) and fills the
rest with the background colour. Each window's projection samples the whole
image's pixel centres there, so the frame is the whole one but at ties: a pixel
whose centre lies on a triangle's edge, or where two surfaces meet at one depth, may
come out the other way under the window's float32 rounding (up to 8 pixels in about
half of paper-static's frames, the detected centres within 0.033 px;
tests/vision/test_render.py). Paper-static's frame took 8.9 ms instead of 22.6 ms in
one run here (benchmarks/bench_camera_stream.py; docs/camera.md). Where a shape cannot be bounded (a
mesh: the KUKA) or the windows would cover most of the image, the whole frame is
rendered as before.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import pybullet as p

from hil_bench.vision import gl
from hil_bench.vision.camera import CameraModel
from hil_bench.vision.scene import visual_corners_mm
from hil_bench.vision.windows import Window, area_px, merge_windows, shape_windows

DEFAULT_NEAR_MM = 100.0
DEFAULT_FAR_MM = 5000.0
#: TinyRenderer's clear colour: every pixel no shape covers
BACKGROUND_RGB = (255, 255, 255)
#: windows covering more of the image than this are rendered as one whole frame
WINDOWED_MAX_SHARE = 0.6


class Renderer:
    """Renders (H, W, 3) uint8 RGB frames of one PyBullet client through one camera."""

    def __init__(
        self,
        camera: CameraModel,
        client_id: int,
        near_mm: float = DEFAULT_NEAR_MM,
        far_mm: float = DEFAULT_FAR_MM,
        *,
        windowed: bool = True,
    ) -> None:
        self.camera = camera
        self.client_id = client_id
        self.near_mm, self.far_mm = near_mm, far_mm
        #: render only the windows that hold shapes (False: always the whole frame)
        self.windowed = windowed
        #: the windows the last frame rendered, px; None: the whole frame
        self.last_windows: list[Window] | None = None
        self._view = gl.view_matrix(camera)
        self._projection = gl.projection_matrix(camera, near_mm, far_mm)
        # windows are found in the image as drawn, before a mirror flips it
        self._drawn_camera = dataclasses.replace(camera, mirrored=False)
        self._background = np.empty((camera.height_px, camera.width_px, 3), dtype=np.uint8)
        self._background[...] = BACKGROUND_RGB  # (a copy of it is a memcpy, its fill is not)

    def render(self) -> npt.NDArray[np.uint8]:
        """One frame, (height_px, width_px, 3) uint8 RGB, row 0 at the top."""
        import cv2  # (on first use: an analytic run never loads OpenCV)

        windows = self.windows() if self.windowed else None
        self.last_windows = windows
        if windows is None:
            width, height = self.camera.width_px, self.camera.height_px
            # OpenCV drops the alpha channel ~40x faster than numpy's strided copy (0.03 ms)
            rgb = cv2.cvtColor(self._draw(width, height, self._projection), cv2.COLOR_RGBA2RGB)
        else:
            rgb = self._compose(windows)
        if self.camera.mirrored:  # a mirror in the optical path: the image flipped left-right
            rgb = cv2.flip(rgb, 1)
        return np.asarray(rgb, dtype=np.uint8)

    def windows(self) -> list[Window] | None:
        """The image windows that hold every drawn shape now (``(col0, row0, col1, row1)``
        px, of the image before a mirror); None: render the whole frame (a shape that
        cannot be bounded or reaches behind the camera, or windows over
        ``WINDOWED_MAX_SHARE`` of the image)."""
        corners_mm = visual_corners_mm(self.client_id)
        if corners_mm is None:
            return None
        camera = self._drawn_camera
        width, height = camera.width_px, camera.height_px
        xy_px = camera.project_mm(corners_mm.reshape(-1, 3))  # (NaN at or behind the camera)
        if not np.isfinite(xy_px).all():  # (inf: a corner a hair in front of it)
            return None
        cols = (xy_px[:, 0] + (width / 2.0 - 0.5)).reshape(-1, 8)
        rows = ((height / 2.0 - 0.5) - xy_px[:, 1]).reshape(-1, 8)
        windows = merge_windows(shape_windows(cols, rows, width, height))
        if sum(area_px(w) for w in windows) > WINDOWED_MAX_SHARE * width * height:
            return None
        return windows

    def _compose(self, windows: list[Window]) -> npt.NDArray[np.uint8]:
        """The frame: background, with each window rendered into its place."""
        camera = self.camera
        frame: npt.NDArray[np.uint8] = self._background.copy()
        for col0, row0, col1, row1 in windows:
            projection = gl.projection_matrix(
                camera, self.near_mm, self.far_mm, (col0, row0, col1, row1)
            )
            drawn = self._draw(col1 - col0, row1 - row0, projection)
            frame[row0:row1, col0:col1] = drawn[:, :, :3]
        return frame

    def _draw(
        self, width_px: int, height_px: int, projection: list[float]
    ) -> npt.NDArray[np.uint8]:
        """TinyRenderer's (height_px, width_px, 4) uint8 RGBA through ``projection``."""
        _, _, rgba, _, _ = p.getCameraImage(
            width_px,
            height_px,
            viewMatrix=self._view,
            projectionMatrix=projection,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            shadow=0,
            lightAmbientCoeff=1.0,
            lightDiffuseCoeff=0.0,
            lightSpecularCoeff=0.0,
            physicsClientId=self.client_id,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height_px, width_px, 4)
