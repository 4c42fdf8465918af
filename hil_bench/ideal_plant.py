"""The ideal image-space plant ``p' = J u + w(t)`` (eq. 18 with a constant Jacobian).

A fast, exact stand-in for the camera-and-robot plant, used by the ADRC tests,
the benchmarks and the loopback driver: ``p`` is the hand's image position
(px, 2), ``u`` the two paired axis controls (mm/s), ``J`` a constant 2x2 image
Jacobian in paired axes (px/mm; off-diagonal entries are cross-coupling) and
``w`` a seeded disturbance (px/s), by default normal with standard deviation
``noise_clip / 3`` clipped to ``+-noise_clip`` per axis, as in the paper's
simulations. ``u`` is held over each period (zero-order hold), so the update
``p += h * (J u + w)`` is exact.
"""

from __future__ import annotations

import random
from collections.abc import Sequence


class IdealImagePlant:
    """``p' = J u + w`` with a held ``u`` and a per-period seeded disturbance ``w``.

    Args:
        j_px_per_mm: 2x2 true Jacobian (rows: image x, y; columns: the two controls).
        p0_px: initial image position (px).
        noise_clip_px_s: clip of the disturbance per axis (px/s); 0 for none.
        seed: seed of the disturbance.
    """

    __slots__ = ("_rng", "_sigma", "clip", "j", "last_disturbance_px_s", "p_px")

    def __init__(
        self,
        j_px_per_mm: Sequence[Sequence[float]],
        p0_px: tuple[float, float] = (0.0, 0.0),
        *,
        noise_clip_px_s: float = 0.0,
        seed: int = 0,
    ) -> None:
        rows = [tuple(float(v) for v in row) for row in j_px_per_mm]
        if len(rows) != 2 or any(len(row) != 2 for row in rows):
            raise ValueError("j_px_per_mm must be 2x2")
        self.j = (rows[0], rows[1])
        self.p_px = [float(p0_px[0]), float(p0_px[1])]
        self.clip = float(noise_clip_px_s)
        self._sigma = self.clip / 3.0
        self._rng = random.Random(seed)
        self.last_disturbance_px_s = (0.0, 0.0)

    def _noise(self) -> float:
        if self.clip <= 0.0:
            return 0.0
        value = self._rng.gauss(0.0, self._sigma)
        return max(-self.clip, min(self.clip, value))

    def step(self, u_mm_s: tuple[float, float], h: float) -> tuple[float, float]:
        """Hold ``u_mm_s`` for ``h`` seconds; return the new image position (px)."""
        (j11, j12), (j21, j22) = self.j
        ux, uy = u_mm_s
        wx, wy = self._noise(), self._noise()
        self.last_disturbance_px_s = (wx, wy)
        self.p_px[0] += h * (j11 * ux + j12 * uy + wx)
        self.p_px[1] += h * (j21 * ux + j22 * uy + wy)
        return self.p_px[0], self.p_px[1]

    def total_disturbance_px_s(
        self, u_mm_s: tuple[float, float], j_hat_px_per_mm: tuple[float, float]
    ) -> tuple[float, float]:
        """Eq. (24): ``a = J u + w - J_hat u`` per axis for the last step's ``w`` (px/s)."""
        (j11, j12), (j21, j22) = self.j
        ux, uy = u_mm_s
        wx, wy = self.last_disturbance_px_s
        return (
            (j11 - j_hat_px_per_mm[0]) * ux + j12 * uy + wx,
            j21 * ux + (j22 - j_hat_px_per_mm[1]) * uy + wy,
        )
