"""The controllers a scenario can name (``controller.kind``), and building one.

* ``adrc``: the paper's ADRC (:mod:`.adrc_law`), from ``controller.preset``, ``x``, ``y``;
* ``ladrc``: the linear ADRC (:mod:`.ladrc`), ``[controller.ladrc]``;
* ``pid``: image-space PID (:mod:`.pid`), ``[controller.pid]``;
* ``broyden``, ``broyden_dynamic``: Broyden IBVS (:mod:`.ibvs`), ``[controller.broyden]``
  and ``[controller.broyden_dynamic]``;
* ``kalman``: Kalman-Jacobian IBVS, ``[controller.kalman]``;
* ``true_jacobian``: IBVS with the plant's true J, a reference only,
  ``[controller.true_jacobian]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

from hil_bench.adrc import ControllerParams
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.controllers.ibvs import (
    BroydenLaw,
    BroydenParams,
    IbvsParams,
    KalmanJacobianLaw,
    KalmanParams,
    TrueJacobianLaw,
)
from hil_bench.controllers.ladrc import LinearAdrcLaw, LinearAdrcParams
from hil_bench.controllers.law import ControlLaw, LawParams
from hil_bench.controllers.pid import PidLaw, PidParams

__all__ = ["BASELINE_PARAMS", "KINDS", "build_law", "law_params"]

#: each baseline's parameter type
BASELINE_PARAMS: Final[dict[str, type[LawParams]]] = {
    "ladrc": LinearAdrcParams,
    "pid": PidParams,
    "broyden": BroydenParams,
    "broyden_dynamic": BroydenParams,
    "kalman": KalmanParams,
    "true_jacobian": IbvsParams,
}
#: every kind, the paper's ADRC first
KINDS: Final[tuple[str, ...]] = ("adrc", *BASELINE_PARAMS)


def law_params(kind: str, values: Mapping[str, Any] | None, where: str) -> LawParams:
    """A baseline's validated parameters from its table (``where`` names it in errors)."""
    return BASELINE_PARAMS[kind].from_mapping(values, where)


def build_law(
    kind: str,
    period_s: float,
    *,
    adrc: ControllerParams | None = None,
    params: LawParams | None = None,
    j_hat_from_probe: bool = False,
) -> ControlLaw:
    """The law of ``kind``: the ADRC from ``adrc``, a baseline from ``params``."""
    if kind == "adrc":
        assert adrc is not None
        return AdrcLaw(adrc, period_s, j_hat_from_probe=j_hat_from_probe)
    assert params is not None
    if kind == "ladrc":
        assert isinstance(params, LinearAdrcParams)
        return LinearAdrcLaw(params)
    if kind == "pid":
        assert isinstance(params, PidParams)
        return PidLaw(params)
    if kind in ("broyden", "broyden_dynamic"):
        assert isinstance(params, BroydenParams)
        return BroydenLaw(params, dynamic=kind == "broyden_dynamic")
    if kind == "kalman":
        assert isinstance(params, KalmanParams)
        return KalmanJacobianLaw(params)
    if kind == "true_jacobian":
        assert isinstance(params, IbvsParams)
        return TrueJacobianLaw(params)
    raise KeyError(kind)
