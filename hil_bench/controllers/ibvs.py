"""Image-based visual servoing with an image Jacobian: the estimates the paper's
introduction names, and the calibrated reference.

All four laws command ``v = gain * pinv(J_hat) (p* - p)`` over the robot axes the
probe moved (plus a target-velocity feed-forward for the dynamic Broyden law), with
the hand speed clamped to ``speed_max_mm_s``. They differ in ``J_hat`` (2 x n px/mm):

* :class:`BroydenLaw` (``broyden``): uncalibrated IBVS with Broyden's rank-one
  secant update in its recursive least-squares form with a forgetting factor
  (Piepmeier and Hollerbach's exponentially weighted Broyden), started from the
  probe's response and updated only when the hand moved at least ``min_motion_mm``.
  It fits the change of the *error* ``e = p* - p`` against the hand's displacement, as
  the classic (static-target) formulation does, so a moving target corrupts it.
* :class:`BroydenLaw` with ``dynamic=True`` (``broyden_dynamic``): Piepmeier's dynamic
  Broyden: the update takes the target's own motion out of the error change (here it
  is measured, so the secant is fitted to the hand's image motion), and the command
  feeds the target's estimated image velocity forward.
* :class:`KalmanJacobianLaw` (``kalman``): the Jacobian's elements as the state of a
  Kalman filter (Qian and Su): a random walk with process noise ``q`` per period,
  measured through ``dp = J dw`` with the image noise of two positions.
* :class:`TrueJacobianLaw` (``true_jacobian``): the plant's true Jacobian, a reference
  only: the best case a full calibration buys.

The hand's displacement ``dw`` between two fresh observations is the robot's own
report of its hand position where it gives one (its encoders), else the commands
sent, integrated over the periods between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from hil_bench.controllers.law import (
    AxisMap,
    ControlLaw,
    FloatArray,
    LawParams,
    LawStart,
    as_vector3,
    clamp_speed,
    jacobian_columns,
)
from hil_bench.controllers.pairing import AxisPairing
from hil_bench.errors import ConfigError
from hil_bench.types import JacobianRows, PixelXY, Vector3

__all__ = [
    "BroydenLaw",
    "BroydenParams",
    "IbvsParams",
    "KalmanJacobianLaw",
    "KalmanParams",
    "TrueJacobianLaw",
]


@dataclass(frozen=True)
class IbvsParams(LawParams):
    """The calibrated reference's parameters (and the common part of the others)."""

    gain_per_s: float = 1.0
    """lambda: the error's commanded decay rate, 1/s."""
    speed_max_mm_s: float = 300.0
    """the hand speed the command is clamped to, mm/s."""

    def __post_init__(self) -> None:
        self._check(gain_per_s=(0.0, 100.0, False), speed_max_mm_s=(0.0, 5000.0, False))


@dataclass(frozen=True)
class BroydenParams(IbvsParams):
    """Broyden IBVS: the IBVS gains, the forgetting factor and the update's gate."""

    forgetting: float = 0.99
    """lambda_f in (0, 1]: the weight of an older secant after one more update."""
    min_motion_mm: float = 1.0
    """the hand displacement below which the Jacobian is not updated, mm."""
    p0_per_mm2: float = 0.01
    """the initial inverse excitation of the RLS update per axis, 1/mm^2 (the trace of P
    is capped at n times it)."""
    target_filter_s: float = 0.1
    """the time constant of the target-velocity estimate (dynamic variant), s."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check(
            forgetting=(0.0, 1.0, False),
            min_motion_mm=(0.0, 100.0, True),
            p0_per_mm2=(0.0, 1e6, False),
            target_filter_s=(0.0, 10.0, True),
        )


@dataclass(frozen=True)
class KalmanParams(IbvsParams):
    """Kalman-filter Jacobian: the IBVS gains and the filter's stated noises."""

    process_noise: float = 1e-4
    """q: the variance each Jacobian element random-walks by per period, (px/mm)^2."""
    measurement_noise_px: float = 1.6667
    """sigma of one measured hand position, px (a displacement has 2 sigma^2)."""
    p0: float = 0.01
    """the initial variance of each element about the probe's estimate, (px/mm)^2."""
    min_motion_mm: float = 0.0
    """the hand displacement below which the filter only predicts, mm."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check(
            process_noise=(0.0, 10.0, True),
            measurement_noise_px=(0.0, 100.0, False),
            p0=(0.0, 100.0, False),
            min_motion_mm=(0.0, 100.0, True),
        )


class _Ibvs(ControlLaw):
    """The common IBVS loop: the command from ``J_hat``, the displacement bookkeeping."""

    logs_jacobian: ClassVar[bool] = True

    def __init__(self, params: IbvsParams, guess_px_per_mm: float = 0.9) -> None:
        self.params = params
        self.guess_px_per_mm = guess_px_per_mm
        self.period_s = 0.0
        self.axes: tuple[int, ...] = (0, 1)
        self.j_hat: FloatArray = np.zeros((2, 2))
        self.axis_map: AxisMap = AxisPairing()
        self._limited = False
        self._velocity: FloatArray = np.zeros(2)
        self._last_hand: FloatArray | None = None
        self._last_target: FloatArray | None = None
        self._last_robot: FloatArray | None = None
        self._moved: FloatArray = np.zeros(2)  # commands sent since the last step, mm
        self._elapsed_s = 0.0

    def start(self, start: LawStart) -> None:
        self.period_s = start.period_s
        self.axis_map = start.axis_map
        self.axes = tuple(start.axes)
        self.j_hat = start.first_jacobian(self.guess_px_per_mm)[:, list(self.axes)]
        n = len(self.axes)
        self._velocity = np.zeros(n)
        self._moved = np.zeros(n)
        self._last_hand = self._last_target = self._last_robot = None
        self._elapsed_s = 0.0
        self._limited = False
        self._started()

    def _started(self) -> None:
        """Reset a subclass's own state (after :meth:`start`)."""

    def _update(
        self, d_hand: FloatArray, d_target: FloatArray, dw: FloatArray, dt_s: float
    ) -> None:
        """Update ``j_hat`` from one interval's image changes (px) and hand move (mm)."""

    def _feed_forward_px_s(self) -> FloatArray:
        """An image velocity the command should add (the dynamic law's target motion)."""
        return np.zeros(2)

    def step(
        self,
        target_px: PixelXY,
        hand_px: PixelXY,
        robot_hand_mm: Vector3 | None = None,
        true_jacobian: JacobianRows | None = None,
    ) -> Vector3:
        hand = np.array(hand_px, dtype=np.float64)
        target = np.array(target_px, dtype=np.float64)
        robot = None if robot_hand_mm is None else np.array(robot_hand_mm)[list(self.axes)]
        dt_s = self._elapsed_s + self.period_s
        if self._last_hand is not None and self._last_target is not None:
            if robot is not None and self._last_robot is not None:
                dw = robot - self._last_robot
            else:
                dw = self._moved + self._velocity * self.period_s
            self._update(hand - self._last_hand, target - self._last_target, dw, dt_s)
        self._prepare(true_jacobian)
        self._last_hand, self._last_target, self._last_robot = hand, target, robot
        self._moved = np.zeros(len(self.axes))
        self._elapsed_s = 0.0
        wanted = self.params.gain_per_s * (target - hand) + self._feed_forward_px_s()
        velocity = np.linalg.pinv(self.j_hat) @ wanted
        self._velocity, self._limited = clamp_speed(velocity, self.params.speed_max_mm_s)
        return as_vector3(self._velocity, self.axes)

    def _prepare(self, true_jacobian: JacobianRows | None) -> None:
        """Set ``j_hat`` for this step's command (the calibrated reference's hook)."""

    def hold(self, applied_mm_s: Vector3) -> None:
        # the hold's command moved the hand too: count it in the next displacement
        self._moved = self._moved + self._velocity * self.period_s
        self._velocity = np.array([applied_mm_s[a] for a in self.axes], dtype=np.float64)
        self._elapsed_s += self.period_s
        # a held (re-sent) clamped command is still at the limit; a zero one is not
        self._limited = self._limited and bool(np.any(self._velocity))

    @property
    def controls_mm_s(self) -> tuple[float, float]:
        """The command through the start's axis map: the two image-axis controls that
        would have sent it (so a peak control is comparable with the ADRC's)."""
        return self.axis_map.to_controller_mm_s(as_vector3(self._velocity, self.axes))

    def predicted_px_s(self, velocity_mm_s: Any) -> tuple[float, float]:
        v = np.array([velocity_mm_s[a] for a in self.axes], dtype=np.float64)
        px = self.j_hat @ v
        return float(px[0]), float(px[1])

    @property
    def at_limit(self) -> bool:
        return self._limited

    def full_jacobian(self) -> FloatArray:
        """``j_hat`` as a (2, 3) Jacobian (zero for the axes it does not drive)."""
        full = np.zeros((2, 3))
        full[:, list(self.axes)] = self.j_hat
        return full

    def estimates(self) -> dict[str, float]:
        return jacobian_columns(self.full_jacobian())

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "params": self.params.to_dict()}


class BroydenLaw(_Ibvs):
    """Uncalibrated IBVS with an exponentially weighted (RLS) Broyden update.

    Args:
        params: the gains, forgetting factor and gate.
        dynamic: Piepmeier's dynamic variant (target motion out of the update, and fed
            forward in the command).
        guess_px_per_mm: the first estimate's paired gain where no probe ran.
    """

    kind: ClassVar[str] = "broyden"

    def __init__(
        self, params: BroydenParams, dynamic: bool = False, guess_px_per_mm: float = 0.9
    ) -> None:
        super().__init__(params, guess_px_per_mm)
        self.broyden = params
        self.dynamic = dynamic
        self._p: FloatArray = np.eye(2)
        self._target_velocity: FloatArray = np.zeros(2)
        #: updates made (a fresh interval whose hand move passed the gate)
        self.updates = 0

    @property
    def name(self) -> str:
        return "broyden_dynamic" if self.dynamic else "broyden"

    def _started(self) -> None:
        n = len(self.axes)
        self._p = self.broyden.p0_per_mm2 * np.eye(n)
        self._target_velocity = np.zeros(2)
        self.updates = 0

    def _update(
        self, d_hand: FloatArray, d_target: FloatArray, dw: FloatArray, dt_s: float
    ) -> None:
        params = self.broyden
        if self.dynamic and dt_s > 0.0:
            tau = params.target_filter_s
            k = dt_s / (tau + dt_s) if tau > 0.0 else 1.0
            self._target_velocity = self._target_velocity + k * (
                d_target / dt_s - self._target_velocity
            )
        if float(np.linalg.norm(dw)) < params.min_motion_mm:
            return
        # the image change the secant must explain: the hand's own (dynamic), or the
        # error's as if the target stood still (the classic update)
        dy = d_hand if self.dynamic else d_hand - d_target
        p = self._p
        pdw = p @ dw
        denominator = params.forgetting + float(dw @ pdw)
        self.j_hat = self.j_hat + np.outer(dy - self.j_hat @ dw, pdw) / denominator
        p = (p - np.outer(pdw, pdw) / denominator) / params.forgetting
        # no excitation along an axis for long makes its P grow without bound
        # (covariance wind-up): keep each axis's at most p0
        limit = params.p0_per_mm2 * len(self.axes)
        trace = float(np.trace(p))
        self._p = p * (limit / trace) if trace > limit else p
        self.updates += 1

    def _feed_forward_px_s(self) -> FloatArray:
        return self._target_velocity if self.dynamic else np.zeros(2)

    def describe(self) -> dict[str, Any]:
        return {"kind": self.name, "params": self.params.to_dict()}


class KalmanJacobianLaw(_Ibvs):
    """IBVS with the Jacobian estimated by a Kalman filter over its elements."""

    kind: ClassVar[str] = "kalman"

    def __init__(self, params: KalmanParams, guess_px_per_mm: float = 0.9) -> None:
        super().__init__(params, guess_px_per_mm)
        self.kalman = params
        self._p: FloatArray = np.eye(4)

    def _started(self) -> None:
        self._p = self.kalman.p0 * np.eye(2 * len(self.axes))

    def _update(
        self, d_hand: FloatArray, d_target: FloatArray, dw: FloatArray, dt_s: float
    ) -> None:
        params = self.kalman
        n = len(self.axes)
        steps = max(1.0, round(dt_s / self.period_s)) if self.period_s > 0 else 1.0
        self._p = self._p + params.process_noise * steps * np.eye(2 * n)  # predict
        if float(np.linalg.norm(dw)) < params.min_motion_mm or not np.any(dw):
            return
        h = np.zeros((2, 2 * n))  # dp = H vec(J), vec row-major
        h[0, :n] = dw
        h[1, n:] = dw
        r = 2.0 * params.measurement_noise_px**2 * np.eye(2)
        state = self.j_hat.reshape(2 * n)
        s = h @ self._p @ h.T + r
        gain = self._p @ h.T @ np.linalg.inv(s)
        state = state + gain @ (d_hand - h @ state)
        self._p = (np.eye(2 * n) - gain @ h) @ self._p
        self.j_hat = state.reshape(2, n)


class TrueJacobianLaw(_Ibvs):
    """IBVS with the plant's true image Jacobian: the calibrated reference only."""

    kind: ClassVar[str] = "true_jacobian"
    needs_truth: ClassVar[bool] = True

    def _prepare(self, true_jacobian: JacobianRows | None) -> None:
        if true_jacobian is None:
            raise ConfigError(
                "controller.kind = true_jacobian: the calibrated reference needs the "
                "plant's true Jacobian, which only a simulation gives"
            )
        self.j_hat = np.asarray(true_jacobian, dtype=np.float64)[:, list(self.axes)]
