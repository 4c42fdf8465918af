"""Render a frame of a PyBullet world through a :class:`CameraModel` (TinyRenderer).

Lighting is flat (ambient 1, no diffuse, specular or shadow) so every surface keeps
its exact URDF colour; that makes colour segmentation exact and costs nothing.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pybullet as p

from hil_bench.vision import gl
from hil_bench.vision.camera import CameraModel

DEFAULT_NEAR_MM = 100.0
DEFAULT_FAR_MM = 5000.0


class Renderer:
    """Renders (H, W, 3) uint8 RGB frames of one PyBullet client through one camera."""

    def __init__(
        self,
        camera: CameraModel,
        client_id: int,
        near_mm: float = DEFAULT_NEAR_MM,
        far_mm: float = DEFAULT_FAR_MM,
    ) -> None:
        self.camera = camera
        self.client_id = client_id
        self._view = gl.view_matrix(camera)
        self._projection = gl.projection_matrix(camera, near_mm, far_mm)

    def render(self) -> npt.NDArray[np.uint8]:
        """One frame, (height_px, width_px, 3) uint8 RGB, row 0 at the top."""
        import cv2  # (on first use: an analytic run never loads OpenCV)

        width, height = self.camera.width_px, self.camera.height_px
        _, _, rgba, _, _ = p.getCameraImage(
            width,
            height,
            viewMatrix=self._view,
            projectionMatrix=self._projection,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            shadow=0,
            lightAmbientCoeff=1.0,
            lightDiffuseCoeff=0.0,
            lightSpecularCoeff=0.0,
            physicsClientId=self.client_id,
        )
        frame = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        # OpenCV drops the alpha channel ~40x faster than numpy's strided copy (0.03 ms)
        rgb = cv2.cvtColor(frame, cv2.COLOR_RGBA2RGB)
        if self.camera.mirrored:  # a mirror in the optical path: the image flipped left-right
            rgb = cv2.flip(rgb, 1)
        return np.asarray(rgb, dtype=np.uint8)
