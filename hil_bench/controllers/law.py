"""The controller interface: a control law from image positions to a hand velocity.

Every controller the bench compares -- the paper's ADRC and each baseline -- is a
:class:`ControlLaw`. The run's :class:`~hil_bench.runner.controller.EyeHandController`
owns what is common to all of them (the direction probe, the stale policy, never
computing from bad data) and calls the law:

* :meth:`ControlLaw.start` once the control directions are known, with a
  :class:`LawStart`: the period, the map of two image-axis controls onto robot axes
  (the probe's pairing or decoupling, or the scenario's pairing), and the probe's
  measured response as a rough first Jacobian estimate. Every law gets the same.
* :meth:`ControlLaw.step` on each fresh observation: target and hand (px), and the
  robot's own report of its hand position (mm, where it reports one) -> the hand
  velocity (x, y, z) mm/s in the robot's base frame. Only the calibrated reference
  also gets the plant's true image Jacobian.
* :meth:`ControlLaw.hold` on a tick it did not step: the velocity that was sent.

What a law exposes for the log and the supervisor: its two image-axis controls
(``controls_mm_s``, where it has them), its own prediction of the image motion a
command makes (``predicted_px_s``, for the wrong-direction rule), whether it is at its
output limit (``at_limit``), its internal estimates (``estimates()``: ADRC states, a
Jacobian estimate) and, for a law with an extended state observer, the true total
disturbance its ESO estimates.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np
import numpy.typing as npt

from hil_bench.adrc.disturbance import total_disturbance_px_s
from hil_bench.controllers.pairing import AXIS_NAMES, AxisPairing
from hil_bench.controllers.probe import Decoupling
from hil_bench.errors import ConfigError
from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = [
    "JACOBIAN_COLUMNS",
    "TRUE_JACOBIAN_COLUMNS",
    "AxisMap",
    "ControlLaw",
    "LawParams",
    "LawStart",
    "PairedLaw",
    "jacobian_columns",
]

AxisMap = AxisPairing | Decoupling
FloatArray = npt.NDArray[np.float64]
_P = TypeVar("_P", bound="LawParams")
_AT_LIMIT = 1.0 - 1e-9  # |u| at least this fraction of its limit is saturated

#: log columns of a 2 x 3 Jacobian estimate, px/mm: image axis, then robot axis
JACOBIAN_COLUMNS: tuple[str, ...] = tuple(
    f"jhat_{i}{r}_px_per_mm" for i in "xy" for r in AXIS_NAMES
)
#: the same for the plant's true Jacobian (a simulation's ground truth)
TRUE_JACOBIAN_COLUMNS: tuple[str, ...] = tuple(
    f"true_j_{i}{r}_px_per_mm" for i in "xy" for r in AXIS_NAMES
)


def jacobian_columns(jacobian: FloatArray) -> dict[str, float]:
    """A (2, 3) Jacobian as its six log columns."""
    flat = np.asarray(jacobian, dtype=np.float64).reshape(6)
    return {name: float(v) for name, v in zip(JACOBIAN_COLUMNS, flat, strict=True)}


@dataclass(frozen=True)
class LawParams:
    """Base of a law's parameter table: frozen fields with defaults; ``from_mapping``
    refuses unknown keys and non-numbers, naming the key."""

    @classmethod
    def from_mapping(cls: type[_P], values: Mapping[str, Any] | None, where: str) -> _P:
        """Build from a TOML table (``where`` names it in errors, e.g. ``controller.pid``)."""
        values = dict(values or {})
        fields = {f.name: f for f in dataclasses.fields(cls)}
        for key, value in values.items():
            if key not in fields:
                known = ", ".join(sorted(fields))
                raise ConfigError(f"{where}.{key}: unknown parameter (known: {known})")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{where}.{key} = {value!r}: must be a number")
        try:
            return cls(**{k: float(v) for k, v in values.items()})
        except ConfigError as exc:
            raise ConfigError(f"{where}.{exc}") from None

    def to_dict(self) -> dict[str, float]:
        """The fields as a plain dict (for meta.json and parameter files)."""
        return dataclasses.asdict(self)

    def _check(self, **rules: tuple[float, float, bool]) -> None:
        """Refuse a field outside (low, high); the bool says whether ``low`` is allowed."""
        for name, (low, high, low_ok) in rules.items():
            value = getattr(self, name)
            below = value < low if low_ok else value <= low
            if not math.isfinite(value) or below or value > high:
                bound = f">= {low:g}" if low_ok else f"> {low:g}"
                raise ConfigError(f"{name} = {value!r}: must be {bound} and <= {high:g}")


@dataclass(frozen=True)
class LawStart:
    """What every law gets before its first step.

    Attributes:
        period_s: the sampling period h, s.
        axis_map: the map of two image-axis controls (mm/s) onto robot axes.
        axes: the robot axes (0, 1, 2 = x, y, z) the law may drive.
        response_px_per_mm: the probe's measured response as a (2, 3) Jacobian (zero
            for unprobed axes), or None where no probe ran.
        gains_px_per_mm: the image's response to each of the two controls through
            ``axis_map`` (from the probe; None without one).
    """

    period_s: float
    axis_map: AxisMap
    axes: tuple[int, ...]
    response_px_per_mm: FloatArray | None = None
    gains_px_per_mm: tuple[float, float] | None = None

    def first_jacobian(self, guess_px_per_mm: float) -> FloatArray:
        """A (2, 3) first Jacobian estimate: the probe's response, else the axis map
        with ``guess_px_per_mm`` on each paired axis (a decoupling's own gain)."""
        if self.response_px_per_mm is not None:
            return np.array(self.response_px_per_mm, dtype=np.float64)
        estimate = np.zeros((2, 3))
        axis_map = self.axis_map
        if isinstance(axis_map, Decoupling):
            i, j = axis_map.axes
            estimate[:, [i, j]] = axis_map.gain * np.linalg.inv(axis_map.matrix)
        else:
            estimate[0, axis_map.x_axis] = axis_map.x_sign * guess_px_per_mm
            estimate[1, axis_map.y_axis] = axis_map.y_sign * guess_px_per_mm
        return estimate


class ControlLaw(ABC):
    """One controller: image positions in, hand velocity out (see the module docstring)."""

    #: the scenario's name for it (``controller.kind``)
    kind: ClassVar[str]
    #: whether :meth:`estimates` has a Jacobian estimate (the log then adds the true J)
    logs_jacobian: ClassVar[bool] = False
    #: whether the law needs the simulation's ground truth (the calibrated reference)
    needs_truth: ClassVar[bool] = False

    @abstractmethod
    def start(self, start: LawStart) -> None:
        """Forget the past and take the control directions; called before the first step."""

    @abstractmethod
    def step(
        self,
        target_px: PixelXY,
        hand_px: PixelXY,
        robot_hand_mm: Vector3 | None = None,
        true_jacobian: JacobianRows | None = None,
    ) -> Vector3:
        """A fresh observation's target and hand (px) -> hand velocity (x, y, z) mm/s.

        ``robot_hand_mm``: the hand position the robot reports (its encoders), None where
        it reports none. ``true_jacobian``: the plant's true image Jacobian, given only
        to a law with ``needs_truth`` (the calibrated reference)."""

    @abstractmethod
    def hold(self, applied_mm_s: Vector3) -> None:
        """A tick on which the law was not stepped: ``applied_mm_s`` was sent instead."""

    @property
    def controls_mm_s(self) -> tuple[float, float] | None:
        """The two image-axis controls u (mm/s) of the last step, where the law has them."""
        return None

    @abstractmethod
    def predicted_px_s(self, velocity_mm_s: Sequence[float]) -> tuple[float, float]:
        """The image velocity (px/s) the law's own model expects from ``velocity_mm_s``."""

    @property
    @abstractmethod
    def at_limit(self) -> bool:
        """Whether the last step's output was at the law's limit (saturated)."""

    def estimates(self) -> dict[str, float]:
        """The law's internal estimates for the log (column name -> value)."""
        return {}

    def true_disturbance_px_s(
        self, true_jacobian: JacobianRows, applied_mm_s: Vector3
    ) -> tuple[float, float] | None:
        """For a law with an ESO: the true total disturbance its z2 estimates, px/s, given
        the plant's true Jacobian and the velocity it applied over the last period."""
        return None

    def describe(self) -> dict[str, Any]:
        """What the law is, for meta.json: its kind and parameters."""
        return {"kind": self.kind}


class PairedLaw(ControlLaw):
    """A law with one control per image axis (mm/s), mapped onto robot axes by the
    start's axis map (the ADRC, the linear ADRC, PID). Its model gain per control and
    its per-axis limits give what it predicts and when it is saturated; a law with an
    ESO (``estimates_disturbance``) also gives the true total disturbance of eq. (24)."""

    axis_map: AxisMap
    #: whether the law's ESO estimates the total disturbance (then it is logged)
    estimates_disturbance: ClassVar[bool] = False

    @property
    @abstractmethod
    def controls_mm_s(self) -> tuple[float, float]:
        """The two image-axis controls u of the last step (or hold), mm/s."""

    @property
    @abstractmethod
    def model_gains_px_per_mm(self) -> tuple[float, float]:
        """The image's response to each control in the law's own model, px/mm."""

    @property
    @abstractmethod
    def limits_mm_s(self) -> tuple[float | None, float | None]:
        """Each control's saturation, mm/s (None: none)."""

    def predicted_px_s(self, velocity_mm_s: Sequence[float]) -> tuple[float, float]:
        u_x, u_y = self.axis_map.to_controller_mm_s(velocity_mm_s)
        g_x, g_y = self.model_gains_px_per_mm
        return g_x * u_x, g_y * u_y

    @property
    def at_limit(self) -> bool:
        u_x, u_y = self.controls_mm_s
        max_x, max_y = self.limits_mm_s
        return (max_x is not None and abs(u_x) >= max_x * _AT_LIMIT) or (
            max_y is not None and abs(u_y) >= max_y * _AT_LIMIT
        )

    def true_disturbance_px_s(
        self, true_jacobian: JacobianRows, applied_mm_s: Vector3
    ) -> tuple[float, float] | None:
        if not self.estimates_disturbance:
            return None
        u = self.axis_map.to_controller_mm_s(applied_mm_s)
        return total_disturbance_px_s(true_jacobian, applied_mm_s, u, self.model_gains_px_per_mm)


def clamp_speed(velocity: FloatArray, speed_max_mm_s: float) -> tuple[FloatArray, bool]:
    """``velocity`` scaled down to at most ``speed_max_mm_s``; and whether it was."""
    speed = float(np.linalg.norm(velocity))
    if speed > speed_max_mm_s:
        return velocity * (speed_max_mm_s / speed), True
    return velocity, False


def as_vector3(velocity: FloatArray, axes: Sequence[int]) -> Vector3:
    """Velocities over ``axes`` as a full (x, y, z) mm/s tuple."""
    full = [0.0, 0.0, 0.0]
    for value, axis in zip(velocity, axes, strict=True):
        full[axis] = float(value)
    return full[0], full[1], full[2]
