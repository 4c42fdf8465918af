"""Finding the control directions by probing: calibration-free, from the image alone.

An ADRC needs the sign of its control gain, and which robot axis each image axis
drives. Without a camera model those come from exploratory moves, as uncalibrated
visual servoing does: :class:`DirectionProbe` moves the hand ``step_mm`` along each
robot axis it may drive and back, at rest before and after each move, and measures
the image displacements (the mean hand position over each rest, after it settles).
From them alone it estimates the 2 x n response matrix ``A`` (px per mm: column ``k``
is how the hand's image moves per mm along robot axis ``k``) and picks:

* a **pairing** (:class:`~hil_bench.controllers.pairing.AxisPairing`): the signed robot
  axis for each image axis that makes both paired gains positive and the smaller
  one largest (the same rule as ``pairing_from_jacobian`` on the true Jacobian); or
* a **decoupling** (:class:`Decoupling`): the fixed transform ``D = g A^-1`` over the
  probed axes, so that image axis ``i`` responds only to control ``i``, with one
  positive gain ``g = sqrt(|det A|)`` (px/mm) on both.

It refuses (:class:`ProbeError`, with the reason) when the hand is not seen, when a
displacement is below ``_SNR`` times the noise measured at rest, when the hand's image
still moves during the rests after the moves (frames that lag the commands by more
than ``settle_ticks``: the rests' fitted drifts fail an F test at 0.1 %, which assumes
white image noise), when
the response
is near-singular (the robot axes move the hand along nearly the same image line),
or, for a pairing, when an image axis responds to the other robot axis with more than
``_MAX_COUPLING`` (0.75) of its paired gain (a camera turned within about 8 deg of 45
deg: a pairing cannot separate the axes well enough, a decoupling can).

It uses no camera model, no robot kinematics and no ground truth: only the hand's
measured image positions, as the controller sees them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hil_bench.controllers.pairing import AXIS_NAMES, AxisPairing, pairing_from_jacobian
from hil_bench.errors import HilBenchError
from hil_bench.types import PixelXY, Vector3

__all__ = ["Decoupling", "DirectionProbe", "ProbeError", "ProbePlan", "ProbeResult"]

_SNR = 6.0  # a displacement must be this many times its noise
_MIN_NOISE_PX = 0.05  # the noise floor assumed when the rests look perfectly still
_MIN_CONDITION = 0.05  # smallest / largest singular value of A
_MAX_COUPLING = 0.75  # a pairing's largest cross gain / paired gain (tan 37 deg)
_ZERO: Vector3 = (0.0, 0.0, 0.0)


class ProbeError(HilBenchError):
    """The probe could not tell the control directions; ``reason`` is a short code
    (``hand_not_seen``, ``below_noise``, ``not_at_rest``, ``near_singular``,
    ``coupled``)."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class ProbePlan:
    """The exploratory moves: ``step_mm`` along each of ``axes`` (0, 1, 2 = x, y, z) and
    back at ``speed_mm_s``; each rest is ``settle_ticks`` ignored then ``average_ticks``
    averaged."""

    step_mm: float = 20.0
    speed_mm_s: float = 200.0
    settle_ticks: int = 5
    average_ticks: int = 4
    axes: tuple[int, ...] = (0, 1)

    def __post_init__(self) -> None:
        if not (self.step_mm > 0 and self.speed_mm_s > 0):
            raise ProbeError("bad_plan", "probe step_mm and speed_mm_s must be > 0")
        if self.settle_ticks < 0 or self.average_ticks < 3 or len(set(self.axes)) < 2:
            raise ProbeError(
                "bad_plan", "a probe needs settle_ticks >= 0, average_ticks >= 3, two axes"
            )


@dataclass
class _Rest:
    samples: list[PixelXY] = field(default_factory=list)
    ticks: list[int] = field(default_factory=list)

    def mean(self) -> npt.NDArray[np.float64]:
        return np.asarray(np.mean(np.asarray(self.samples, dtype=np.float64), axis=0))

    def trend(self) -> tuple[npt.NDArray[np.float64], float, npt.NDArray[np.float64]]:
        """The least-squares drift (2,) px/tick over the rest, its sum of squared tick
        offsets (ticks^2), and the residuals (m, 2) px about the mean and the drift."""
        p = np.asarray(self.samples, dtype=np.float64)
        t = np.asarray(self.ticks, dtype=np.float64)
        t -= t.mean()
        stt = float(t @ t)
        slope = (t @ (p - p.mean(axis=0))) / stt if stt > 0 else np.zeros(2)
        return slope, stt, p - p.mean(axis=0) - np.outer(t, slope)


class DirectionProbe:
    """The probe's moves, one tick at a time: :meth:`command` gives each tick's hand
    velocity (mm/s) from the tick's measured hand position, and None once done; then
    :meth:`result` estimates the response.

    Args:
        period_s: the control period, s.
        plan: the moves.
    """

    def __init__(self, period_s: float, plan: ProbePlan | None = None) -> None:
        self.plan = plan = plan or ProbePlan()
        self.move_ticks = max(1, math.ceil(plan.step_mm / (plan.speed_mm_s * period_s)))
        self.speed_mm_s = plan.step_mm / (self.move_ticks * period_s)  # exactly step_mm
        rest = plan.settle_ticks + plan.average_ticks
        # (velocity, ticks, rest index or -1): a rest, then out and back along each axis
        self._steps: list[tuple[Vector3, int, int]] = [(_ZERO, rest, 0)]
        for k, axis in enumerate(plan.axes):
            for sign, index in ((1.0, 2 * k + 1), (-1.0, 2 * k + 2)):
                velocity = [0.0, 0.0, 0.0]
                velocity[axis] = sign * self.speed_mm_s
                self._steps.append(((velocity[0], velocity[1], velocity[2]), self.move_ticks, -1))
                self._steps.append((_ZERO, rest, index))
        self._rests = [_Rest() for _ in range(2 * len(plan.axes) + 1)]
        self._step = 0
        self._tick_in_step = 0
        self.ticks = 0
        #: every tick's (velocity sent, hand px seen or None)
        self.trace: list[tuple[Vector3, PixelXY | None]] = []

    @property
    def done(self) -> bool:
        """Whether every move has been made (the next :meth:`command` returns None)."""
        return self._step >= len(self._steps)

    @property
    def total_ticks(self) -> int:
        """How many ticks the probe takes."""
        return sum(ticks for _, ticks, _ in self._steps)

    def command(self, hand_px: PixelXY | None, fresh: bool = True) -> Vector3 | None:
        """This tick's velocity (mm/s), given the hand seen now (``fresh``: a new
        observation; a repeated one is not measured again); None when the probe is done.

        Raises:
            ProbeError: the hand was not seen during a rest.
        """
        if self._step >= len(self._steps):
            return None
        velocity, ticks, rest = self._steps[self._step]
        if rest >= 0 and fresh and self._tick_in_step >= self.plan.settle_ticks:
            if hand_px is None:
                raise ProbeError(
                    "hand_not_seen",
                    "probe: the hand is not seen, outside the image or not detected (tick "
                    f"{self.ticks} of the probe, at rest): nothing to measure the control "
                    "directions from",
                )
            self._rests[rest].samples.append(hand_px)
            self._rests[rest].ticks.append(self.ticks)
        self.trace.append((velocity, hand_px))
        self.ticks += 1
        self._tick_in_step += 1
        if self._tick_in_step >= ticks:
            self._step, self._tick_in_step = self._step + 1, 0
        return velocity

    def _check_at_rest(self) -> None:
        """Refuse when the hand's image drifted during the rests after the moves: an F
        test (0.1 %) of the rests' fitted drifts against the noise left about them, as a
        camera whose frames lag the commands by more than ``settle_ticks`` shows."""
        trends = [rest.trend() for rest in self._rests]
        residuals = np.concatenate([r for _, _, r in trends])
        dof = sum(len(rest.samples) - 2 for rest in self._rests)
        if dof <= 0:
            return
        variance = max(float(np.sum(residuals**2)) / (2 * dof), _MIN_NOISE_PX**2)
        moved = trends[1:]  # the rests after a move (the first is before anything moved)
        drift_dof = 2 * len(moved)
        chi2 = sum(float(slope @ slope) * stt for slope, stt, _ in moved) / variance
        limit = drift_dof * _f_quantile_0999(drift_dof, 2 * dof)
        if chi2 > limit:
            drift = max(float(np.linalg.norm(slope)) for slope, _, _ in moved)
            raise ProbeError(
                "not_at_rest",
                f"probe: the hand's image still moved during the rests after the moves (up "
                f"to {drift:.2f} px per tick, noise {math.sqrt(variance):.2f} px; F "
                f"{chi2 / drift_dof:.1f} > {limit / drift_dof:.1f}): the frames lag the "
                f"commands by more than settle_ticks = {self.plan.settle_ticks}; raise "
                "controller.probe.settle_ticks",
            )

    def result(self) -> ProbeResult:
        """The response measured (call once :meth:`command` has returned None).

        Raises:
            ProbeError: a displacement is below the noise, the hand was still moving in a
                rest, or the response is near-singular.
        """
        for index, rest in enumerate(self._rests):
            if len(rest.samples) < 2:
                plan = self.plan
                raise ProbeError(
                    "hand_not_seen",
                    f"probe: rest {index} had {len(rest.samples)} fresh observation(s) after "
                    f"its settle_ticks = {plan.settle_ticks} (2 needed of average_ticks = "
                    f"{plan.average_ticks}): the camera's frames come too late or too seldom; "
                    "raise controller.probe.settle_ticks or average_ticks",
                )
        means = [r.mean() for r in self._rests]
        residuals = np.concatenate(
            [
                np.asarray(r.samples, dtype=np.float64) - m
                for r, m in zip(self._rests, means, strict=True)
            ]
        )
        n = self.plan.average_ticks
        noise_px = max(float(np.sqrt(np.mean(residuals**2) * n / (n - 1))), _MIN_NOISE_PX)
        self._check_at_rest()
        step = self.plan.step_mm
        floor_px = _SNR * noise_px * math.sqrt(2.0 / n)
        columns, weak = [], []
        for k, axis in enumerate(self.plan.axes):
            before, out, back = means[2 * k], means[2 * k + 1], means[2 * k + 2]
            column = ((out - before) + (out - back)) / (2.0 * step)
            moved_px = float(np.linalg.norm(column)) * step
            if moved_px < floor_px:  # an axis the camera does not see: it drives nothing
                weak.append(f"robot {AXIS_NAMES[axis]} {moved_px:.2f} px")
                column = np.zeros(2)
            columns.append(column)
        if len(self.plan.axes) - len(weak) < 2:
            raise ProbeError(
                "below_noise",
                f"probe: a {step:g} mm move moved the hand, in the image, {', '.join(weak)}: "
                f"below {_SNR:g} x the noise of a rest's mean ({floor_px:.2f} px; image "
                f"noise {noise_px:.2f} px per sample), so fewer than two robot axes are seen; "
                "a longer step (controller.probe.step_mm) or more averaging is needed",
            )
        response = np.column_stack(columns)
        seen = response[:, np.linalg.norm(response, axis=0) > 0]
        singular = np.linalg.svd(seen, compute_uv=False)
        if singular[-1] < _MIN_CONDITION * singular[0]:
            raise ProbeError(
                "near_singular",
                f"probe: robot axes {', '.join(AXIS_NAMES[a] for a in self.plan.axes)} move "
                "the hand along nearly the same image direction (singular values "
                f"{singular[0]:.3f}, {singular[-1]:.4f} px/mm): the camera cannot tell them apart",
            )
        return ProbeResult(
            axes=self.plan.axes,
            response_px_per_mm=tuple(tuple(float(v) for v in row) for row in response),
            noise_px=noise_px,
            ticks=self.ticks,
            step_mm=step,
        )


def _f_quantile_0999(d1: int, d2: int) -> float:
    """The 99.9 % quantile of the F distribution with ``d1``, ``d2`` degrees of freedom
    (Paulson's cube-root normal approximation: 5.48 for F(8, 20), exactly 5.44)."""
    z = 3.0902  # the standard normal's 99.9 % quantile
    c1, c2 = 2.0 / (9.0 * d1), 2.0 / (9.0 * d2)
    a, b = 1.0 - c2, 1.0 - c1
    quad = a * a - z * z * c2
    if quad <= 0.0:  # too few degrees of freedom for the approximation: never refuse
        return math.inf
    root = (a * b + math.sqrt(a * a * b * b - quad * (b * b - z * z * c1))) / quad
    return root**3


@dataclass(frozen=True)
class ProbeResult:
    """What the probe measured: ``response_px_per_mm`` is 2 rows (image x, y) of one
    column per probed robot axis (``axes``)."""

    axes: tuple[int, ...]
    response_px_per_mm: tuple[tuple[float, ...], ...]
    noise_px: float
    ticks: int
    step_mm: float

    def jacobian_px_per_mm(self) -> npt.NDArray[np.float64]:
        """The response as a (2, 3) image Jacobian over x, y, z (zero for unprobed axes)."""
        full = np.zeros((2, 3))
        for k, axis in enumerate(self.axes):
            full[:, axis] = [row[k] for row in self.response_px_per_mm]
        return full

    def pairing(self) -> AxisPairing:
        """The signed robot axis for each image axis (both paired gains positive), by
        the rule ``pairing_from_jacobian`` applies to a true Jacobian.

        Raises:
            ProbeError: no pairing has two gains, or an image axis responds to the other
                robot axis with more than ``_MAX_COUPLING`` of its paired gain.
        """
        a = self.jacobian_px_per_mm()
        pairing = pairing_from_jacobian(a, self.axes)
        if min(pairing.effective_gains_px_per_mm(a)) <= 0.0:
            raise ProbeError(
                "near_singular", "probe: no two robot axes move the hand along both image axes"
            )
        coupling = self.coupling(pairing)
        if coupling > _MAX_COUPLING:
            raise ProbeError(
                "coupled",
                f"probe: an image axis moves almost as much with the other robot axis "
                f"(coupling {coupling:.2f}; response {np.round(a[:, list(self.axes)], 3).tolist()} "
                'px/mm): a pairing cannot separate them; use controller.decouple = "probe"',
            )
        return pairing

    def coupling(self, pairing: AxisPairing) -> float:
        """The largest cross gain over its paired gain, for ``pairing``."""
        a = self.jacobian_px_per_mm()
        i, j = pairing.x_axis, pairing.y_axis
        return float(max(abs(a[0, j]) / abs(a[0, i]), abs(a[1, i]) / abs(a[1, j])))

    def decoupling(self) -> Decoupling:
        """The fixed transform over the two probed axes with the best-conditioned
        response (the largest ``|det|``) that gives both image axes one positive gain
        ``sqrt(|det A|)``."""
        full = self.jacobian_px_per_mm()
        best: tuple[float, int, int] | None = None
        for i in self.axes:
            for j in self.axes:
                det = abs(float(np.linalg.det(full[:, [i, j]])))
                if i < j and (best is None or det > best[0]):
                    best = (det, i, j)
        assert best is not None  # a plan has two axes
        _, i, j = best
        a = full[:, [i, j]]
        gain = math.sqrt(abs(float(np.linalg.det(a))))
        return Decoupling(axes=(i, j), matrix=gain * np.linalg.inv(a), gain=gain)


class Decoupling:
    """``U[axes] = matrix @ (u_x, u_y)``: a fixed 2 x 2 map of the two controls (mm/s)
    onto two robot axes, with the image responding ``gain`` px/mm to each on its own
    axis (``A @ matrix = gain * I`` for the probed ``A``)."""

    def __init__(self, axes: tuple[int, int], matrix: npt.ArrayLike, gain: float) -> None:
        self.axes = axes
        self.matrix = np.asarray(matrix, dtype=np.float64)
        self.gain = gain
        self._inverse = np.linalg.inv(self.matrix)
        m = self.matrix
        self._m = (float(m[0, 0]), float(m[0, 1]), float(m[1, 0]), float(m[1, 1]))

    def to_robot_velocity_mm_s(self, u_x: float, u_y: float) -> Vector3:
        """Controller outputs (mm/s) -> Cartesian hand velocity U (x, y, z) mm/s."""
        m00, m01, m10, m11 = self._m
        velocity = [0.0, 0.0, 0.0]
        velocity[self.axes[0]] = m00 * u_x + m01 * u_y
        velocity[self.axes[1]] = m10 * u_x + m11 * u_y
        return velocity[0], velocity[1], velocity[2]

    def to_controller_mm_s(self, velocity_mm_s: Sequence[float]) -> tuple[float, float]:
        """Cartesian U (x, y, z) mm/s -> the (u_x, u_y) that would have sent it."""
        v = np.array([velocity_mm_s[self.axes[0]], velocity_mm_s[self.axes[1]]])
        u = self._inverse @ v
        return float(u[0]), float(u[1])

    def names(self) -> tuple[str, str]:
        """The map as two strings, e.g. ``("+0.71x-0.71y", "+0.71x+0.71y")``."""
        a, b = (AXIS_NAMES[i] for i in self.axes)
        return tuple(  # type: ignore[return-value]
            f"{self.matrix[0, k]:+.3f}{a}{self.matrix[1, k]:+.3f}{b}" for k in range(2)
        )
