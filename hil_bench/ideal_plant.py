"""The ideal plant of eq. (18) with a constant Jacobian: ``W' = U``, ``p' = J U + w(t)``.

A fast, exact stand-in for the camera-and-robot plant, used by the ADRC tests, the
benchmarks and the loopback driver (and so ``hil-bench ideal``). ``p`` is the hand's
image position (px, 2); ``U`` the control, either the two paired axis controls
(``J`` 2x2, px/mm, off-diagonal entries are cross-coupling) or a Cartesian hand
velocity (``J`` 2x3), mm/s; ``W`` the integral of ``U``, mm (the hand's position for
a 2x3 plant). ``w`` is a disturbance of the motion, px/s: a constant part plus, by
default, a seeded normal draw per period with standard deviation
``noise_clip_px_s / 3`` clipped to ``+-noise_clip_px_s`` per axis, as in the paper's
simulations. ``U`` is held over each period (zero-order hold), so the update
``p += h * (J U + w)`` is exact.

Errors are the project's: a Jacobian that is not 2x2 or 2x3, or a parameter that
is not finite, is a :class:`~hil_bench.errors.ConfigError`, as is a period ``h``
that is not finite and > 0; a control that is not finite or has the wrong length
is a :class:`~hil_bench.errors.LimitError` (refused: the plant does not move).
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence

from hil_bench.adrc.disturbance import total_disturbance_px_s
from hil_bench.errors import ConfigError, LimitError
from hil_bench.types import JacobianRows, PixelXY

__all__ = ["IdealImagePlant"]


class IdealImagePlant:
    """``p' = J U + w`` with a held ``U`` and a per-period seeded disturbance ``w``.

    Args:
        j_px_per_mm: the true Jacobian, 2 rows of 2 (paired controls) or 3 (Cartesian), px/mm.
        p0_px: initial image position, px.
        w0_mm: initial ``W``, mm (as many as ``J`` has columns; default zeros).
        noise_clip_px_s: clip of the random disturbance per axis, px/s; 0 for none.
        constant_disturbance_px_s: a constant disturbance added every period, px/s.
        seed: seed of the random disturbance.

    Raises:
        ConfigError: ``J`` is not 2x2 or 2x3, or a value is not finite.
    """

    __slots__ = (
        "_constant",
        "_rng",
        "_sigma",
        "clip",
        "j",
        "last_disturbance_px_s",
        "p_px",
        "w_mm",
    )

    def __init__(
        self,
        j_px_per_mm: Sequence[Sequence[float]],
        p0_px: PixelXY = (0.0, 0.0),
        *,
        w0_mm: Sequence[float] | None = None,
        noise_clip_px_s: float = 0.0,
        constant_disturbance_px_s: PixelXY = (0.0, 0.0),
        seed: int = 0,
    ) -> None:
        rows = [tuple(float(v) for v in row) for row in j_px_per_mm]
        if len(rows) != 2 or len(rows[0]) not in (2, 3) or len(rows[1]) != len(rows[0]):
            raise ConfigError(f"j_px_per_mm = {j_px_per_mm!r}: must be 2x2 or 2x3")
        columns = len(rows[0])
        w0 = [0.0] * columns if w0_mm is None else [float(v) for v in w0_mm]
        if len(w0) != columns:
            raise ConfigError(f"w0_mm = {w0_mm!r}: must have {columns} components")
        for name, values in (
            ("j_px_per_mm", (*rows[0], *rows[1])),
            ("p0_px", tuple(p0_px)),
            ("w0_mm", tuple(w0)),
            ("constant_disturbance_px_s", tuple(constant_disturbance_px_s)),
        ):
            if not all(math.isfinite(v) for v in values):
                raise ConfigError(f"{name} = {values!r}: every component must be finite")
        if len(p0_px) != 2:
            raise ConfigError(f"p0_px = {p0_px!r}: must be 2 numbers, px")
        if not (math.isfinite(noise_clip_px_s) and noise_clip_px_s >= 0.0):
            raise ConfigError(f"noise_clip_px_s = {noise_clip_px_s!r}: must be finite and >= 0")
        self.j = (rows[0], rows[1])
        self.p_px = [float(p0_px[0]), float(p0_px[1])]
        self.w_mm = w0
        self.clip = float(noise_clip_px_s)
        self._sigma = self.clip / 3.0
        self._constant = (float(constant_disturbance_px_s[0]), float(constant_disturbance_px_s[1]))
        self._rng = random.Random(seed)
        self.last_disturbance_px_s = (0.0, 0.0)

    def _noise(self) -> float:
        value = self._rng.gauss(0.0, self._sigma)
        return max(-self.clip, min(self.clip, value))

    def step(self, u_mm_s: Sequence[float], h: float) -> PixelXY:
        """Hold ``u_mm_s`` (one value per column of ``J``) for ``h`` s; the new image px.

        Raises:
            LimitError: ``u_mm_s`` has the wrong length or is not finite.
            ConfigError: ``h`` is not finite and > 0.
        """
        row_x, row_y = self.j
        if len(u_mm_s) != len(row_x) or not all(math.isfinite(v) for v in u_mm_s):
            raise LimitError(f"u_mm_s = {u_mm_s!r}: must be {len(row_x)} finite numbers")
        if not (math.isfinite(h) and h > 0.0):
            raise ConfigError(f"h = {h!r} s: must be finite and > 0")
        w = self._constant
        if self.clip > 0.0:
            w = (w[0] + self._noise(), w[1] + self._noise())
        self.last_disturbance_px_s = w
        p, w_mm = self.p_px, self.w_mm
        if len(u_mm_s) == 2:
            ux, uy = u_mm_s
            p[0] += h * (row_x[0] * ux + row_x[1] * uy + w[0])
            p[1] += h * (row_y[0] * ux + row_y[1] * uy + w[1])
        else:
            ux, uy, uz = u_mm_s
            p[0] += h * (row_x[0] * ux + row_x[1] * uy + row_x[2] * uz + w[0])
            p[1] += h * (row_y[0] * ux + row_y[1] * uy + row_y[2] * uz + w[1])
            w_mm[2] += h * uz
        w_mm[0] += h * ux
        w_mm[1] += h * uy
        return p[0], p[1]

    @property
    def jacobian_rows(self) -> JacobianRows:
        """``J`` as two rows of three, px/mm (a 2x2 ``J`` gets a zero third column)."""
        row_x, row_y = (tuple(r) + (0.0,) * (3 - len(r)) for r in self.j)
        return (row_x[0], row_x[1], row_x[2]), (row_y[0], row_y[1], row_y[2])

    def total_disturbance_px_s(
        self, u_mm_s: tuple[float, float], j_hat_px_per_mm: tuple[float, float]
    ) -> PixelXY:
        """Eq. (24) for the last step of a 2x2 plant, px/s: ``a = J u + w - J_hat u``."""
        velocity = (u_mm_s[0], u_mm_s[1], 0.0)
        return total_disturbance_px_s(
            self.jacobian_rows, velocity, u_mm_s, j_hat_px_per_mm, self.last_disturbance_px_s
        )
