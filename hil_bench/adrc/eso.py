"""Extended state observers (ESO), discretised at period ``h``.

* :class:`ExtendedStateObserver` is eq. (8) for a plant of any order ``n``: it
  keeps ``n + 1`` states ``z1 .. z_{n+1}``, the last one estimating the total
  disturbance ``x_{n+1} = f(...) + w`` of eq. (6). Its gains are
  ``g_i(e1) = beta_i * fal(e1, alpha_i, delta_i)``, which satisfy condition (10).
* :class:`SecondOrderESO` is eq. (28), the ``n = 1`` case used by the eye-hand
  controller, written out for speed.

Discretisation (the form of Han's discrete ADRC): at each sample the innovation
``e1 = z1 - y`` uses the newest measurement ``y``, and the input term uses the
control ``u`` that was *applied* over the period just ended (the saturated one,
so the observer does not wind up). States are updated together from their old
values (forward Euler).
"""

from __future__ import annotations

from collections.abc import Sequence

from hil_bench.adrc.fal import Fal
from hil_bench.adrc.validation import check_finite, check_nonzero, check_positive
from hil_bench.errors import ParameterError


class SecondOrderESO:
    """Eq. (28), one axis: ``z1`` estimates the output ``y`` and ``z2`` the total disturbance.

    ``z1' = z2 - b1 * fal(z1 - y, alpha1, delta1) + b0 * u``,
    ``z2' = -b2 * fal(z1 - y, alpha2, delta2)``.

    Args:
        b1, b2: observer gains (> 0).
        alpha1, alpha2: fal exponents in (0, 1).
        delta1, delta2: fal band half-widths (> 0), unit of ``y`` (px).
        b0: input gain (!= 0), unit of ``y'`` per unit of ``u`` (px per mm for
            ``J_hat``).
        h: sampling period (> 0), s.
    """

    __slots__ = ("_fal1", "_fal2", "b0", "b1", "b2", "h", "z1", "z2")

    def __init__(
        self,
        b1: float,
        alpha1: float,
        delta1: float,
        b2: float,
        alpha2: float,
        delta2: float,
        b0: float,
        h: float,
    ) -> None:
        self.b1 = check_positive("eso_b1", b1)
        self.b2 = check_positive("eso_b2", b2)
        self._fal1 = Fal(alpha1, delta1, name_alpha="eso_alpha1", name_delta="eso_delta1_px")
        self._fal2 = Fal(alpha2, delta2, name_alpha="eso_alpha2", name_delta="eso_delta2_px")
        self.b0 = check_nonzero("j_hat_px_per_mm", b0)
        self.h = check_positive("h", h)
        self.z1 = 0.0
        self.z2 = 0.0

    def reset(self, z1: float, z2: float = 0.0) -> None:
        """Put the estimates at ``z1`` (unit of ``y``) and ``z2`` (unit of ``y``/s)."""
        self.z1 = float(z1)
        self.z2 = float(z2)

    def step(self, y: float, u: float) -> tuple[float, float]:
        """Take measurement ``y`` and the applied input ``u``; return ``(z1, z2)``."""
        e1 = self.z1 - y
        z2 = self.z2
        self.z1 += self.h * (z2 - self.b1 * self._fal1(e1) + self.b0 * u)
        self.z2 = z2 - self.h * self.b2 * self._fal2(e1)
        return self.z1, self.z2


class ExtendedStateObserver:
    """Eq. (8): an ESO of order ``n + 1`` for an ``n``-th order plant (5).

    Args:
        gains: ``n + 1`` triples ``(beta_i, alpha_i, delta_i)`` for
            ``g_i(e1) = beta_i * fal(e1, alpha_i, delta_i)``, ``i = 1 .. n+1``.
        b0: the known input gain of eq. (5) (!= 0).
        h: sampling period (> 0), s.

    ``z[i]`` estimates ``x^{(i)}`` for ``i < n`` and ``z[n]`` the extended state.
    """

    __slots__ = ("_fals", "b0", "betas", "h", "z")

    def __init__(self, gains: Sequence[tuple[float, float, float]], b0: float, h: float) -> None:
        if len(gains) < 2:
            raise ParameterError("gains", gains, "need at least 2 triples (n >= 1)")
        self.betas = [check_positive(f"eso_b{i + 1}", g[0]) for i, g in enumerate(gains)]
        self._fals = [
            Fal(g[1], g[2], name_alpha=f"eso_alpha{i + 1}", name_delta=f"eso_delta{i + 1}")
            for i, g in enumerate(gains)
        ]
        self.b0 = check_nonzero("b0", b0)
        self.h = check_positive("h", h)
        self.z = [0.0] * len(gains)

    @property
    def order(self) -> int:
        """The plant order ``n`` (the observer has ``n + 1`` states)."""
        return len(self.z) - 1

    def reset(self, z: Sequence[float]) -> None:
        """Set all ``n + 1`` estimates."""
        if len(z) != len(self.z):
            raise ParameterError("z", z, f"need {len(self.z)} values")
        self.z = [check_finite(f"z{i + 1}", v) for i, v in enumerate(z)]

    def step(self, y: float, u: float) -> list[float]:
        """Take measurement ``y`` and the applied input ``u``; return the new estimates."""
        z = self.z
        n = len(z) - 1
        e1 = z[0] - y
        h = self.h
        new = [
            z[i] + h * ((z[i + 1] if i < n else 0.0) - self.betas[i] * self._fals[i](e1))
            for i in range(n + 1)
        ]
        new[n - 1] += h * self.b0 * u
        self.z = new
        return list(new)
