"""Discrete-time stability of the eye-hand ADRC at a sampling period ``h``.

Inside the fal bands every fal is linear with slope ``delta**(alpha - 1)``, the
*largest* small-signal gain fal ever has (outside the band ``fal(e)/e =
|e|**(alpha - 1)`` is smaller). So the loop linearised in the bands is the
worst case for the discrete step, and its eigenvalues tell whether a period is
usable:

* spectral radius ``< 1``: the sampled loop is stable near the target;
* every eigenvalue with a non-negative real part as well: no sample-to-sample
  alternation (the period-2 ringing that forward Euler adds when ``h`` is too
  long). This is what "without oscillation" means for choosing ``h``.

The linearised state per axis is ``(x1, z1, z2, p, u_prev)`` — TD output, ESO
estimates, the plant's image coordinate and the control applied over the last
period — and the plant is ``p' = J u`` with a true 2x2 image Jacobian ``J`` in
paired axes (its off-diagonal entries couple the axes). The map is exactly the
update of :class:`~hil_bench.adrc.axis.AxisADRC`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hil_bench.adrc.params import AxisParams, ControllerParams

_STATES_PER_AXIS = 5
#: eigenvalues this close to 0 count as 0 (the structural zeros of the delayed input)
_ZERO_TOLERANCE = 1e-9


def _band_gains(p: AxisParams) -> tuple[float, float, float, float]:
    """Small-signal gains (1/s) of the TD, the two ESO terms and the NLSEF."""
    return (
        p.td_r * p.td_delta_px ** (p.td_alpha - 1.0),
        p.eso_b1 * p.eso_delta1_px ** (p.eso_alpha1 - 1.0),
        p.eso_b2 * p.eso_delta2_px ** (p.eso_alpha2 - 1.0),
        p.nlsef_k0 * p.nlsef_delta_px ** (p.nlsef_alpha - 1.0),
    )


def _step(
    state: npt.NDArray[np.float64],
    params: Sequence[AxisParams],
    h: float,
    j_true: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """One linearised sample of both axes (reference 0, no disturbance)."""
    new = np.empty_like(state)
    u_new = np.empty(2)
    for axis, p in enumerate(params):
        x1, z1, z2, _p, u_prev = state[axis * 5 : axis * 5 + 5]
        k_td, l1, l2, k_c = _band_gains(p)
        y = state[axis * 5 + 3]
        x1n = x1 - h * k_td * x1
        e = z1 - y
        z1n = z1 + h * (z2 - l1 * e + p.j_hat_px_per_mm * u_prev)
        z2n = z2 - h * l2 * e
        u = (k_c * (x1n - z1n) - z2n) / p.j_hat_px_per_mm
        u_new[axis] = u
        new[axis * 5 : axis * 5 + 3] = (x1n, z1n, z2n)
        new[axis * 5 + 4] = u
    p_old = state[[3, 8]]
    p_new = p_old + h * (j_true @ u_new)
    new[3], new[8] = p_new
    return new


def linearised_eigenvalues(
    params: ControllerParams, h: float, j_true: Sequence[Sequence[float]]
) -> npt.NDArray[np.complex128]:
    """Eigenvalues of the sampled loop linearised in the fal bands.

    Args:
        params: both axes' parameters.
        h: sampling period, s.
        j_true: the true 2x2 image Jacobian in paired axes, px/mm.
    """
    jac = np.asarray(j_true, dtype=float).reshape(2, 2)
    size = 2 * _STATES_PER_AXIS
    matrix = np.empty((size, size))
    axes = (params.x, params.y)
    for column in range(size):
        basis = np.zeros(size)
        basis[column] = 1.0
        matrix[:, column] = _step(basis, axes, h, jac)
    return np.asarray(np.linalg.eigvals(matrix), dtype=np.complex128)


@dataclass(frozen=True)
class PeriodAssessment:
    """What a sampling period gives: spectral radius and the most negative real part."""

    period_s: float
    spectral_radius: float
    min_real_part: float

    @property
    def stable(self) -> bool:
        """All eigenvalues strictly inside the unit circle."""
        return self.spectral_radius < 1.0

    @property
    def non_alternating(self) -> bool:
        """Stable, and no eigenvalue with a negative real part (no period-2 ringing)."""
        return self.stable and self.min_real_part >= -_ZERO_TOLERANCE


def assess_period(
    params: ControllerParams, h: float, j_true: Sequence[Sequence[float]]
) -> PeriodAssessment:
    """Assess sampling period ``h`` (s) for ``params`` on a plant with true Jacobian ``j_true``."""
    eig = linearised_eigenvalues(params, h, j_true)
    return PeriodAssessment(h, float(np.max(np.abs(eig))), float(np.min(eig.real)))


def longest_period_s(
    params: ControllerParams,
    j_true: Sequence[Sequence[float]],
    *,
    non_alternating: bool = True,
    upper_s: float = 1.0,
    resolution_s: float = 1e-4,
) -> float:
    """The longest period (s) on a ``resolution_s`` grid below which every period qualifies.

    Scans upwards from ``resolution_s`` and stops at the first period that is
    unstable (or, with ``non_alternating``, alternating).
    """
    h = resolution_s
    best = 0.0
    while h <= upper_s:
        result = assess_period(params, h, j_true)
        ok = result.non_alternating if non_alternating else result.stable
        if not ok:
            break
        best = h
        h += resolution_s
    return best
