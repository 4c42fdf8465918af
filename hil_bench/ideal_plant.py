"""The ideal image-space plant ``p' = J u + w(t)`` (eq. 18 with a constant Jacobian).

A fast, exact stand-in for the camera-and-robot plant, used by the ADRC tests
and ``hil-bench ideal``: ``p`` is the hand's image position
(px, 2), ``u`` the two paired axis controls (mm/s), ``J`` a constant 2x2 image
Jacobian in paired axes (px/mm; off-diagonal entries are cross-coupling) and
``w`` a seeded disturbance (px/s), by default normal with standard deviation
``noise_clip / 3`` clipped to ``+-noise_clip`` per axis, as in the paper's
simulations. ``u`` is held over each period (zero-order hold), so the update
``p += h * (J u + w)`` is exact.

Errors are the project's: a Jacobian that is not 2x2 finite numbers, a start
that is not 2 finite numbers, a negative or non-finite clip, or a period ``h``
that is not finite and > 0 is a :class:`~hil_bench.errors.ConfigError`; a
control ``u`` that is not 2 finite numbers is a
:class:`~hil_bench.errors.LimitError` (refused, the plant does not move).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

from hil_bench.errors import ConfigError, LimitError


class IdealImagePlant:
    """``p' = J u + w`` with a held ``u`` and a per-period seeded disturbance ``w``.

    Args:
        j_px_per_mm: 2x2 true Jacobian (rows: image x, y; columns: the two controls).
        p0_px: initial image position (px).
        noise_clip_px_s: clip of the disturbance per axis (px/s); 0 for none.
        seed: seed of the disturbance.

    Raises:
        ConfigError: ``j_px_per_mm`` is not 2x2 finite numbers, ``p0_px`` not 2 finite
            numbers, or ``noise_clip_px_s`` not finite and >= 0.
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
        rows = [_finite(row, 2, "j_px_per_mm row", ConfigError) for row in j_px_per_mm]
        if len(rows) != 2:
            raise ConfigError(f"j_px_per_mm must be 2x2 px/mm, got {len(rows)} rows")
        self.j = (rows[0], rows[1])
        self.p_px = list(_finite(p0_px, 2, "p0_px", ConfigError))
        self.clip = float(noise_clip_px_s)
        if not (math.isfinite(self.clip) and self.clip >= 0.0):
            raise ConfigError(f"noise_clip_px_s = {noise_clip_px_s!r}: must be finite and >= 0")
        self._sigma = self.clip / 3.0
        self._rng = random.Random(seed)
        self.last_disturbance_px_s = (0.0, 0.0)

    def _noise(self) -> float:
        if self.clip <= 0.0:
            return 0.0
        value = self._rng.gauss(0.0, self._sigma)
        return max(-self.clip, min(self.clip, value))

    def step(self, u_mm_s: tuple[float, float], h: float) -> tuple[float, float]:
        """Hold ``u_mm_s`` (mm/s) for ``h`` seconds; return the new image position (px).

        Raises:
            LimitError: ``u_mm_s`` is not 2 finite numbers (the plant does not move).
            ConfigError: ``h`` is not finite and > 0.
        """
        (j11, j12), (j21, j22) = self.j
        ux, uy = _finite(u_mm_s, 2, "u_mm_s", LimitError)
        if not (math.isfinite(h) and h > 0.0):
            raise ConfigError(f"h = {h!r} s: must be finite and > 0")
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


def _finite(
    values: Sequence[float], length: int, name: str, error: type[ConfigError | LimitError]
) -> tuple[float, ...]:
    """``values`` as ``length`` finite floats; ``error`` naming ``name`` otherwise."""
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise error(f"{name} must be {length} numbers, got {values!r}") from None
    if len(out) != length or not all(math.isfinite(v) for v in out):
        raise error(f"{name} must be {length} finite numbers, got {values!r}")
    return out
