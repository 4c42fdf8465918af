"""Parameters of one ADRC axis (eqs. 27-30) and of the two-axis controller (eq. 25).

Field names follow the paper's symbols (Tables I-III) with the unit where it
has one; all pixel quantities are in image pixels, ``j_hat_px_per_mm`` is the
guess ``J_hat`` of the diagonal Jacobian entry and ``u_max_mm_s`` an optional
saturation of the axis control. Building an :class:`AxisParams` checks every
field and raises :class:`~hil_bench.errors.ParameterError` naming the first bad
one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from hil_bench.adrc.validation import check_alpha, check_nonzero, check_positive
from hil_bench.errors import ParameterError


@dataclass(frozen=True, slots=True)
class AxisParams:
    """One axis of the eye-hand ADRC; symbols of Tables I-III in brackets."""

    td_alpha: float
    """TD exponent [alpha0], in (0, 1)."""
    td_delta_px: float
    """TD linear band [delta0], px, > 0."""
    td_r: float
    """TD speed factor [r], > 0."""
    eso_alpha1: float
    """ESO first exponent [alpha1], in (0, 1)."""
    eso_delta1_px: float
    """ESO first band [delta1], px, > 0."""
    eso_b1: float
    """ESO first gain [b1], > 0."""
    eso_alpha2: float
    """ESO second exponent [alpha2], in (0, 1)."""
    eso_delta2_px: float
    """ESO second band [delta2], px, > 0."""
    eso_b2: float
    """ESO second gain [b2], > 0."""
    nlsef_alpha: float
    """NLSEF exponent [alpha], in (0, 1)."""
    nlsef_delta_px: float
    """NLSEF band [delta], px, > 0."""
    nlsef_k0: float
    """NLSEF gain [k0], > 0."""
    j_hat_px_per_mm: float
    """Guess of the Jacobian's diagonal entry [J_hat_11 or J_hat_22], px/mm, != 0."""
    u_max_mm_s: float | None = None
    """Optional saturation of the axis control, mm/s, > 0; None for none."""

    def __post_init__(self) -> None:
        for name in ("td_alpha", "eso_alpha1", "eso_alpha2", "nlsef_alpha"):
            check_alpha(name, getattr(self, name))
        for name in (
            "td_delta_px",
            "td_r",
            "eso_delta1_px",
            "eso_b1",
            "eso_delta2_px",
            "eso_b2",
            "nlsef_delta_px",
            "nlsef_k0",
        ):
            check_positive(name, getattr(self, name))
        check_nonzero("j_hat_px_per_mm", self.j_hat_px_per_mm)
        if self.u_max_mm_s is not None:
            check_positive("u_max_mm_s", self.u_max_mm_s)

    @classmethod
    def from_mapping(cls, values: dict[str, Any], where: str = "axis") -> AxisParams:
        """Build from a mapping (a TOML table); unknown or missing keys are refused.

        ``where`` prefixes error messages (for example ``"presets.toml: axis.table1"``).
        """
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(f"{where}.{unknown[0]}", values[unknown[0]], "unknown parameter")
        required = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING}
        missing = sorted(required - set(values))
        if missing:
            raise ParameterError(f"{where}.{missing[0]}", None, "missing parameter")
        try:
            return cls(**values)
        except ParameterError as exc:
            raise ParameterError(f"{where}.{exc.name}", exc.value, exc.requirement) from None

    def replace(self, **changes: Any) -> AxisParams:
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (for logs and config files)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """The two-axis controller of eq. (25): one :class:`AxisParams` per image axis."""

    x: AxisParams
    y: AxisParams
    name: str = "custom"

    def to_dict(self) -> dict[str, Any]:
        """Both axes as plain dicts."""
        return {"name": self.name, "x": self.x.to_dict(), "y": self.y.to_dict()}
