"""OpenGL view and projection matrices for PyBullet, built from a :class:`CameraModel`.

PyBullet works in metres and takes 16 floats in column-major (OpenGL) order. The
OpenGL eye frame is the camera frame of :mod:`.camera` turned by diag(1, -1, -1):
x right, y up, looking along -z. The projection puts the principal point at the
image centre, so a rendered pixel lands where :meth:`CameraModel.project_mm` says.

TinyRenderer puts NDC x = -1 on the centre of pixel column 0 side and samples pixel
centres at integer NDC pixel coordinates; the terms ``proj[0, 2] = 1/W`` and
``proj[1, 2] = 1/H`` shift the image by half a pixel so that pixel (col, row) covers
centred coordinates ``x = col + 0.5 - W/2``, ``y = H/2 - row - 0.5`` (measured in
tests/vision/test_render.py).

A ``window`` ``(col0, row0, col1, row1)`` px (half-open, a
:data:`~hil_bench.vision.windows.Window`) renders only that part of the image:
the same projection, scaled and shifted so that the window's pixel (c, r) samples
where the whole image's pixel (col0 + c, row0 + r) does (the same in exact
arithmetic; TinyRenderer's float32 may round a tie the other way,
tests/vision/test_render.py).
"""

from __future__ import annotations

import numpy as np

from hil_bench.errors import ConfigError
from hil_bench.types import FloatArray
from hil_bench.vision.camera import CameraModel
from hil_bench.vision.windows import Window

_CV_TO_GL = np.diag([1.0, -1.0, -1.0])


def view_matrix_4x4(camera: CameraModel) -> FloatArray:
    """World (m) -> OpenGL eye (m) as a (4, 4) row-major matrix."""
    view = np.eye(4)
    view[:3, :3] = _CV_TO_GL @ camera.rotation
    view[:3, 3] = _CV_TO_GL @ (camera.translation_mm / 1000.0)
    return view


def projection_matrix_4x4(
    camera: CameraModel,
    near_mm: float,
    far_mm: float,
    window: Window | None = None,
) -> FloatArray:
    """OpenGL projection (4, 4) row-major from the pinhole intrinsics; near/far in mm;
    ``window`` ``(col0, row0, col1, row1)`` px, half-open: only that part of the image."""
    if not 0 < near_mm < far_mm:
        raise ConfigError(f"need 0 < near_mm < far_mm, got {near_mm}, {far_mm}")
    w_px, h_px = camera.width_px, camera.height_px
    col0, row0, col1, row1 = (0, 0, w_px, h_px) if window is None else window
    cw_px, ch_px = col1 - col0, row1 - row0
    if cw_px <= 0 or ch_px <= 0:
        raise ConfigError(f"window {window}: needs a width and a height > 0")
    n, f = near_mm / 1000.0, far_mm / 1000.0
    proj = np.zeros((4, 4))
    proj[0, 0] = 2.0 * camera.fx_px / cw_px
    proj[1, 1] = 2.0 * camera.fy_px / ch_px
    if window is None:  # the half-pixel shift
        proj[0, 2] = 1.0 / w_px
        proj[1, 2] = 1.0 / h_px
    else:  # the same shift, and the window's centre moved to the image's
        proj[0, 2] = 1.0 + (2.0 * col0 + 1.0 - w_px) / cw_px
        proj[1, 2] = (h_px + 1.0 - 2.0 * row0 - ch_px) / ch_px
    proj[2, 2] = -(f + n) / (f - n)
    proj[2, 3] = -2.0 * f * n / (f - n)
    proj[3, 2] = -1.0
    return proj


def view_matrix(camera: CameraModel) -> list[float]:
    """The view matrix as PyBullet's 16 floats (column-major)."""
    return [float(v) for v in view_matrix_4x4(camera).T.ravel()]


def projection_matrix(
    camera: CameraModel,
    near_mm: float,
    far_mm: float,
    window: Window | None = None,
) -> list[float]:
    """The projection matrix as PyBullet's 16 floats (column-major)."""
    return [float(v) for v in projection_matrix_4x4(camera, near_mm, far_mm, window).T.ravel()]
