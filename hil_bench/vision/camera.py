"""Pinhole camera with the paper's optics and a pose in Euler angles.

Convention (see docs/camera.md):

* Rotation ``R = Rz(psi) @ Ry(theta) @ Rx(phi)`` (Z-Y-X, angles in degrees) maps
  work-frame coordinates into the camera frame, and ``T`` is the work-frame origin
  expressed in the camera frame: ``P_c = R @ W + T`` (mm). The camera sits at
  ``C = -R.T @ T``.
* Camera frame: x to the right of the image, y down the image, z along the optical
  axis (forward).
* Image coordinates in px with the origin at the image centre, **x to the right and
  y up**: ``x_px = fx * Xc / Zc``, ``y_px = -fy * Yc / Zc`` with ``fx = f / pitch_x``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hil_bench.errors import ConfigError
from hil_bench.types import FloatArray

PAPER_F_MM = 6.0
PAPER_WIDTH_PX = 582
PAPER_HEIGHT_PX = 512
PAPER_PITCH_X_MM = 4.9 / 582
PAPER_PITCH_Y_MM = 3.7 / 512

# name -> (psi, theta, phi) in degrees, T in mm
PRESETS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    # the paper's pose, read literally under this module's convention
    "paper": ((80.0, -70.0, -160.0), (40.0, 10.0, 1500.0)),
    # looking straight down from 1500 mm above the work-frame point (0, -225, 0):
    # R = Rx(180 deg) so image x = +x_work and image y = +y_work
    "overhead": ((0.0, 0.0, 180.0), (0.0, -225.0, 1500.0)),
    # looking straight down from 1000 mm above (0, -380, 0), the middle of the SCARA's
    # reach: the paper's scenarios (the circle of eq. (42) included) fit its workspace
    "workcell": ((0.0, 0.0, 180.0), (0.0, -380.0, 1000.0)),
}


def rotation_zyx_deg(psi_deg: float, theta_deg: float, phi_deg: float) -> FloatArray:
    """``Rz(psi) @ Ry(theta) @ Rx(phi)``, a (3, 3) rotation matrix."""
    a, b, c = (math.radians(v) for v in (psi_deg, theta_deg, phi_deg))
    rz = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0, 0, 1]])
    ry = np.array([[math.cos(b), 0.0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0.0, math.cos(b)]])
    rx = np.array([[1, 0, 0], [0.0, math.cos(c), -math.sin(c)], [0.0, math.sin(c), math.cos(c)]])
    return np.asarray(rz @ ry @ rx, dtype=np.float64)


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera: intrinsics in mm and px, pose as Euler angles (deg) and T (mm)."""

    psi_deg: float = 0.0
    theta_deg: float = 0.0
    phi_deg: float = 180.0
    t_mm: tuple[float, float, float] = (0.0, 0.0, 1500.0)
    f_mm: float = PAPER_F_MM
    width_px: int = PAPER_WIDTH_PX
    height_px: int = PAPER_HEIGHT_PX
    pitch_x_mm: float = PAPER_PITCH_X_MM
    pitch_y_mm: float = PAPER_PITCH_Y_MM
    rotation: FloatArray = field(init=False, repr=False, compare=False)
    translation_mm: FloatArray = field(init=False, repr=False, compare=False)
    _rows: tuple[tuple[float, float, float], ...] = field(init=False, repr=False, compare=False)
    """The rotation's rows as plain floats, for the per-point (scalar) methods."""

    def __post_init__(self) -> None:
        if self.f_mm <= 0 or self.pitch_x_mm <= 0 or self.pitch_y_mm <= 0:
            raise ConfigError("f_mm and pixel pitches must be > 0")
        if self.width_px <= 0 or self.height_px <= 0:
            raise ConfigError("image size must be > 0 px")
        rot = rotation_zyx_deg(self.psi_deg, self.theta_deg, self.phi_deg)
        object.__setattr__(self, "rotation", rot)
        object.__setattr__(self, "translation_mm", np.asarray(self.t_mm, dtype=np.float64))
        rows = tuple((float(r[0]), float(r[1]), float(r[2])) for r in rot)
        object.__setattr__(self, "_rows", rows)

    @classmethod
    def from_preset(cls, name: str) -> CameraModel:
        """The camera of a named preset (``"paper"``, ``"overhead"`` or ``"workcell"``)."""
        if name not in PRESETS:
            raise ConfigError(f"unknown camera preset {name!r}; known: {sorted(PRESETS)}")
        (psi, theta, phi), t_mm = PRESETS[name]
        return cls(psi_deg=psi, theta_deg=theta, phi_deg=phi, t_mm=t_mm)

    @property
    def fx_px(self) -> float:
        """Focal length in x pixels, f / pitch_x."""
        return self.f_mm / self.pitch_x_mm

    @property
    def fy_px(self) -> float:
        """Focal length in y pixels, f / pitch_y."""
        return self.f_mm / self.pitch_y_mm

    @property
    def position_mm(self) -> FloatArray:
        """The camera centre in the work frame, (3,) mm."""
        return np.asarray(-self.rotation.T @ self.translation_mm, dtype=np.float64)

    def to_camera_mm(self, points_mm: npt.ArrayLike) -> FloatArray:
        """Work-frame points (N, 3) or (3,) mm -> camera-frame points, same shape."""
        pts = np.asarray(points_mm, dtype=np.float64)
        return np.asarray(pts @ self.rotation.T + self.translation_mm, dtype=np.float64)

    def project_mm(self, points_mm: npt.ArrayLike) -> FloatArray:
        """Work-frame points (N, 3) or (3,) mm -> centred image px (N, 2) or (2,).

        Points at or behind the camera (Zc <= 0) give NaN.
        """
        pc = self.to_camera_mm(points_mm)
        z = pc[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x_px = np.where(z > 0, self.fx_px * pc[..., 0] / z, np.nan)
            y_px = np.where(z > 0, -self.fy_px * pc[..., 1] / z, np.nan)
        return np.stack([x_px, y_px], axis=-1)

    def _camera_point_mm(self, point_mm: Sequence[float]) -> tuple[float, float, float]:
        """One work-frame point (3,) mm -> camera frame, in plain floats."""
        x, y, z = float(point_mm[0]), float(point_mm[1]), float(point_mm[2])
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rows
        tx, ty, tz = self.t_mm
        return (
            r00 * x + r01 * y + r02 * z + tx,
            r10 * x + r11 * y + r12 * z + ty,
            r20 * x + r21 * y + r22 * z + tz,
        )

    def project_point_mm(self, point_mm: Sequence[float]) -> tuple[float, float]:
        """One work-frame point (3,) mm -> centred image px (x, y); NaN at or behind the camera.

        The same as :meth:`project_mm` for one point, without numpy (the per-sample path).
        """
        xc, yc, zc = self._camera_point_mm(point_mm)
        if not zc > 0.0:
            return math.nan, math.nan
        return self.fx_px * xc / zc, -self.fy_px * yc / zc

    def in_image(self, p_px: Sequence[float], margin_px: float = 0.0) -> bool:
        """Whether a centred image point (2,) lies inside the image, ``margin_px`` from its edge."""
        x, y = float(p_px[0]), float(p_px[1])
        return abs(x) < self.width_px / 2 - margin_px and abs(y) < self.height_px / 2 - margin_px

    def ray_mm(self, p_px: npt.ArrayLike) -> FloatArray:
        """Direction (3,) in the work frame of the viewing ray through centred px (2,)."""
        p = np.asarray(p_px, dtype=np.float64)
        d_cam = np.array([p[0] / self.fx_px, -p[1] / self.fy_px, 1.0])
        return np.asarray(self.rotation.T @ d_cam, dtype=np.float64)

    def backproject_px(self, p_px: npt.ArrayLike, plane_z_mm: float) -> FloatArray:
        """The point (3,) mm on the plane z = plane_z_mm whose image is ``p_px`` (2,).

        Raises :class:`ConfigError` if the ray is parallel to the plane or meets it
        behind the camera.
        """
        d = self.ray_mm(p_px)
        c = self.position_mm
        if abs(d[2]) < 1e-12:
            raise ConfigError(f"ray through {p_px!r} px is parallel to the plane z = {plane_z_mm}")
        s = (plane_z_mm - c[2]) / d[2]
        if s <= 0:
            raise ConfigError(f"plane z = {plane_z_mm} mm is behind the camera at {p_px!r} px")
        return np.asarray(c + s * d, dtype=np.float64)

    def jacobian_rows_px_per_mm(
        self, point_mm: Sequence[float]
    ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """The image Jacobian d(p_px)/d(W_mm) at a work-frame point (3,), as two rows of 3."""
        xc, yc, zc = self._camera_point_mm(point_mm)
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self._rows
        gx = self.fx_px / (zc * zc)
        gy = -self.fy_px / (zc * zc)
        return (
            (gx * (a0 * zc - xc * c0), gx * (a1 * zc - xc * c1), gx * (a2 * zc - xc * c2)),
            (gy * (b0 * zc - yc * c0), gy * (b1 * zc - yc * c1), gy * (b2 * zc - yc * c2)),
        )

    def jacobian_px_per_mm(self, point_mm: npt.ArrayLike) -> FloatArray:
        """The image Jacobian d(p_px)/d(W_mm) at a work-frame point (3,): shape (2, 3)."""
        point = np.asarray(point_mm, dtype=np.float64)
        return np.array(self.jacobian_rows_px_per_mm(point.tolist()), dtype=np.float64)
