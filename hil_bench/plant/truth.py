"""Ground truth for diagnostics: the total disturbance a(t) of eq. (24)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hil_bench.plant.pairing import AxisPairing

FloatArray = npt.NDArray[np.float64]


def total_disturbance_px_s(
    jacobian_px_per_mm: FloatArray,
    velocity_mm_s: FloatArray,
    pairing: AxisPairing,
    j_hat_px_per_mm: tuple[float, float],
    noise_rate_px_s: FloatArray,
) -> FloatArray:
    """a = J U - diag(J_hat) u + w, (2,) px/s, generalising eq. (24) to any pairing.

    ``u = pairing.to_controller_mm_s(U)`` are the two controller outputs that U came
    from; ``w`` (2,) px/s is the rate of the measurement noise, i.e. the external
    disturbance as the ESO sees it through the measured position.
    """
    p_dot = np.asarray(jacobian_px_per_mm, dtype=np.float64) @ np.asarray(velocity_mm_s)
    u_x, u_y = pairing.to_controller_mm_s(velocity_mm_s)
    modelled = np.array([j_hat_px_per_mm[0] * u_x, j_hat_px_per_mm[1] * u_y])
    return np.asarray(p_dot - modelled + np.asarray(noise_rate_px_s), dtype=np.float64)
