"""What a driver is given to build itself: a small, typed slice of the run.

The runner builds one :class:`DriverContext` from the scenario; no driver reads
the scenario schema. Each driver takes what it needs: a lockstep driver the
period, the in-process plant the plant config and the plant service's settings,
a double the start pixel and the seed, and every driver its own ``options`` (the
caller's, such as ``gui=True``; URI options arrive separately in the
:class:`~drivers.registry.DriverSpec`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Literal

from hil_bench.errors import ConfigError
from hil_bench.types import PixelXY

if TYPE_CHECKING:  # not imported at run time: choosing a double must not load PyBullet
    from hil_bench.plant import PlantConfig
    from hil_bench.server import ServiceConfig

__all__ = ["DriverContext", "TimeModeName", "check_time_mode", "check_timing"]

TimeModeName = Literal["lockstep", "realtime"]


def check_time_mode(time_mode: str) -> None:
    """Raise :class:`ConfigError` unless ``time_mode`` is ``"lockstep"`` or ``"realtime"``."""
    if time_mode not in ("lockstep", "realtime"):
        raise ConfigError(f"time_mode = {time_mode!r}: must be 'lockstep' or 'realtime'")


def check_timing(time_mode: str, period_s: float) -> None:
    """:func:`check_time_mode`, and :class:`ConfigError` unless ``period_s`` is finite and > 0."""
    check_time_mode(time_mode)
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ConfigError(f"period_s = {period_s!r}: must be finite and > 0")


@dataclass(frozen=True, slots=True)
class DriverContext:
    """The run's facts a driver may use.

    Attributes:
        time_mode: ``"lockstep"`` (plant time moves only on ``advance``) or ``"realtime"``.
        period_s: the controller's sampling period ``h``, s.
        seed: the run's seed (a double's noise, a plant's image noise is in ``plant``).
        hand_start_px: where the hand starts in the image, px.
        plant: the plant, for a driver that builds one in-process (its
            ``physics_step_s`` is the longest physics step).
        service: the plant service's robot-controller settings (servo cycle,
            watchdog, acceleration limit), for a driver that runs one in-process
            (None: the service's defaults).
        base_dir: folder relative paths (a log file) are relative to.
        options: the caller's options for this driver, by name (a driver refuses
            names it does not know).
    """

    time_mode: TimeModeName = "lockstep"
    period_s: float = 0.02
    seed: int = 0
    hand_start_px: PixelXY = (0.0, 0.0)
    plant: PlantConfig | None = None
    service: ServiceConfig | None = None
    base_dir: Path | None = None
    options: Mapping[str, object] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        check_timing(self.time_mode, self.period_s)

    @property
    def lockstep(self) -> bool:
        """True in lockstep mode."""
        return self.time_mode == "lockstep"

    def refuse_unknown_options(self, driver: str, known: tuple[str, ...] = ()) -> None:
        """Raise :class:`ConfigError` naming any option in ``options`` not in ``known``."""
        unknown = sorted(set(self.options) - set(known))
        if unknown:
            allowed = ", ".join(known) if known else "none"
            raise ConfigError(
                f"driver {driver}: unknown option(s) {', '.join(unknown)} (it takes: {allowed})"
            )
