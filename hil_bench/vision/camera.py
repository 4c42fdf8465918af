"""Pinhole camera with the paper's optics and a pose in Euler angles.

Convention (see docs/camera.md):

* Rotation ``R = Rz(psi) @ Ry(theta) @ Rx(phi)`` (Z-Y-X, angles in degrees) maps
  work-frame coordinates into the camera frame, and ``T`` is the work-frame origin
  expressed in the camera frame: ``P_c = R @ W + T`` (mm). The camera sits at
  ``C = -R.T @ T``.
* Camera frame: x to the right of the image, y down the image, z along the optical
  axis (forward).
* Image coordinates in px with the origin at the image centre, **x to the right and
  y up**: ``x_px = fx * Xc / Zc``, ``y_px = -fy * Yc / Zc`` with ``fx = f / pitch_x``;
  a ``mirrored`` camera (a mirror in the optical path) flips x: ``x_px = -fx * Xc / Zc``.

Other ways to give a pose (each returns a new :class:`CameraModel`):
:meth:`CameraModel.looking_at` (eye, target, up), :meth:`CameraModel.rolled` (turned
about its optical axis) and :meth:`CameraModel.orbited` (tilted about its image axes
around the point where its optical axis meets a plane).
"""

from __future__ import annotations

import dataclasses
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


def _rx(deg: float) -> FloatArray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(deg: float) -> FloatArray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(deg: float) -> FloatArray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_zyx_deg(rotation: npt.ArrayLike) -> tuple[float, float, float]:
    """``(psi, theta, phi)`` in degrees with ``rotation = Rz(psi) @ Ry(theta) @ Rx(phi)``."""
    r = np.asarray(rotation, dtype=np.float64)
    theta = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
    if abs(math.cos(theta)) > 1e-9:
        psi = math.atan2(float(r[1, 0]), float(r[0, 0]))
        phi = math.atan2(float(r[2, 1]), float(r[2, 2]))
    else:  # gimbal lock: psi and phi turn about the same axis; put it all in phi
        psi = 0.0
        phi = math.atan2(-float(r[2, 0]) * float(r[0, 1]), float(r[1, 1]))
    return math.degrees(psi), math.degrees(theta), math.degrees(phi)


def rotation_zyx_deg(psi_deg: float, theta_deg: float, phi_deg: float) -> FloatArray:
    """``Rz(psi) @ Ry(theta) @ Rx(phi)``, a (3, 3) rotation matrix."""
    return np.asarray(_rz(psi_deg) @ _ry(theta_deg) @ _rx(phi_deg), dtype=np.float64)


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
    mirrored: bool = False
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

    def with_pose(self, rotation: npt.ArrayLike, position_mm: npt.ArrayLike) -> CameraModel:
        """This camera's intrinsics at a new pose: ``rotation`` (3, 3) maps work-frame
        directions into the camera frame, the camera centre is at ``position_mm`` (3,)."""
        r = np.asarray(rotation, dtype=np.float64)
        psi, theta, phi = euler_zyx_deg(r)
        exact = rotation_zyx_deg(psi, theta, phi)  # T from the angles the model keeps
        t = -exact @ np.asarray(position_mm, dtype=np.float64)
        return dataclasses.replace(
            self,
            psi_deg=psi,
            theta_deg=theta,
            phi_deg=phi,
            t_mm=(float(t[0]), float(t[1]), float(t[2])),
        )

    def looking_at(
        self,
        eye_mm: Sequence[float],
        target_mm: Sequence[float],
        up: Sequence[float] = (0.0, 1.0, 0.0),
    ) -> CameraModel:
        """This camera at ``eye_mm`` (3,), its optical axis through ``target_mm`` (3,),
        ``up`` (3,, work frame) pointing up the image as far as it can."""
        eye = np.asarray(eye_mm, dtype=np.float64)
        forward = np.asarray(target_mm, dtype=np.float64) - eye
        if np.linalg.norm(forward) < 1e-9:
            raise ConfigError("the camera's eye and target are the same point")
        z = forward / np.linalg.norm(forward)
        u = np.asarray(up, dtype=np.float64)
        down = -(u - float(u @ z) * z)
        if np.linalg.norm(down) < 1e-9:
            raise ConfigError("the camera's up vector is parallel to its viewing direction")
        y = down / np.linalg.norm(down)
        x = np.cross(y, z)
        return self.with_pose(np.array([x, y, z]), eye)

    def rolled(self, roll_deg: float) -> CameraModel:
        """This camera turned by ``roll_deg`` about its optical axis (right-handed about
        the viewing direction), in place: the image turns the other way."""
        return self.with_pose(_rz(roll_deg).T @ self.rotation, self.position_mm)

    def orbited(self, tilt_x_deg: float, tilt_y_deg: float, plane_z_mm: float = 0.0) -> CameraModel:
        """This camera turned by ``tilt_x_deg`` about its image x axis, then ``tilt_y_deg``
        about its (new) image y axis (right-handed), around the point where its optical
        axis meets the plane z = ``plane_z_mm``: it keeps looking at that point."""
        pivot = self.backproject_px((0.0, 0.0), plane_z_mm)
        body = _rx(tilt_x_deg) @ _ry(tilt_y_deg)  # the turn, in the camera's own axes
        rotation = body.T @ self.rotation
        centre = pivot + rotation.T @ (self.rotation @ (self.position_mm - pivot))
        return self.with_pose(rotation, centre)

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
        sx = -self.fx_px if self.mirrored else self.fx_px
        with np.errstate(divide="ignore", invalid="ignore"):
            x_px = np.where(z > 0, sx * pc[..., 0] / z, np.nan)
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
        sx = -self.fx_px if self.mirrored else self.fx_px
        return sx * xc / zc, -self.fy_px * yc / zc

    def in_image(self, p_px: Sequence[float], margin_px: float = 0.0) -> bool:
        """Whether a centred image point (2,) lies inside the image, ``margin_px`` from its edge."""
        x, y = float(p_px[0]), float(p_px[1])
        return abs(x) < self.width_px / 2 - margin_px and abs(y) < self.height_px / 2 - margin_px

    def ray_mm(self, p_px: npt.ArrayLike) -> FloatArray:
        """Direction (3,) in the work frame of the viewing ray through centred px (2,)."""
        p = np.asarray(p_px, dtype=np.float64)
        sx = -self.fx_px if self.mirrored else self.fx_px
        d_cam = np.array([p[0] / sx, -p[1] / self.fy_px, 1.0])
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
        gx = (-self.fx_px if self.mirrored else self.fx_px) / (zc * zc)
        gy = -self.fy_px / (zc * zc)
        return (
            (gx * (a0 * zc - xc * c0), gx * (a1 * zc - xc * c1), gx * (a2 * zc - xc * c2)),
            (gy * (b0 * zc - yc * c0), gy * (b1 * zc - yc * c1), gy * (b2 * zc - yc * c2)),
        )

    def jacobian_px_per_mm(self, point_mm: npt.ArrayLike) -> FloatArray:
        """The image Jacobian d(p_px)/d(W_mm) at a work-frame point (3,): shape (2, 3)."""
        point = np.asarray(point_mm, dtype=np.float64)
        return np.array(self.jacobian_rows_px_per_mm(point.tolist()), dtype=np.float64)
