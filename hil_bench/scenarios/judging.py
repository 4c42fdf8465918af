"""The scenario tables that let a run judge itself: ``[supervise]`` and ``[expect]``.

``[supervise]`` sets the controller-side supervisor's limits (every rule is on by
default; ``enabled = false`` switches the supervisor off). ``[expect]`` lists what
a passing run must show; each field left out is not checked. See
``docs/scenarios.md`` and ``docs/verdicts.md``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]

__all__ = ["STOP_REASONS", "ExpectSpec", "SuiteSpec", "SuperviseSpec"]

STOP_REASONS = (
    "watchdog_stop",
    "robot_fault",
    "robot_disabled",
    "no_fresh_obs",
    "feature_lost",
    "wrong_direction",
    "diverging",
    "saturated",
    "hand_stalled",
    "non_finite_control",
    "plant_lag",
    "link_timeout",
    "link_lost",
)
"""The supervisor's reasons (docs/verdicts.md)."""


class SuperviseSpec(BaseModel):
    """``[supervise]``: when the supervisor stops a run (docs/verdicts.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = True
    stale_periods: PositiveInt = 10
    """No fresh observation (stale, repeated or a capture stamp that does not advance)
    for this many periods in a row."""
    feature_lost_s: PositiveFloat = 0.5
    """The hand or the target not found in the image for longer than this, s."""
    direction_window_s: PositiveFloat = 1.0
    """The window over which the image motion is compared with the command, s."""
    direction_px: PositiveFloat = 30.0
    """Over the window, the hand moved this far against the command on one axis, or
    the error grew this much more than the target moved: a wrong control direction
    or a diverging run, px."""
    saturated_s: PositiveFloat = 2.0
    """The control at its saturation limit, or the plant reporting a speed or
    acceleration limit (``LIMIT_ACTIVE``), for longer than this, s."""
    stall_s: PositiveFloat = 1.0
    """A hand commanded to move (mean speed above ``stall_mm_s``) that moved less than
    ``stall_px`` in the image over this long, s."""
    stall_mm_s: PositiveFloat = 20.0
    stall_px: PositiveFloat = 2.0
    plant_lag_s: PositiveFloat = 0.5
    """Real time: the plant's clock falling behind the loop's by more than this, s."""


class ExpectSpec(BaseModel):
    """``[expect]``: what a passing run shows; a field left out is not checked."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    settle_samples: NonNegativeInt | None = None
    """Inside the threshold from at most this sample on, to the end of the run."""
    settle_s: NonNegativeFloat | None = None
    """The same, as run time, s."""
    reach_samples: NonNegativeInt | None = None
    """First inside the threshold by this sample (the paper's stop rule)."""
    final_error_px: PositiveFloat | None = None
    tail_rms_px: PositiveFloat | None = None
    """RMS error over the run's tail window (``run.tail_s``), px."""
    overshoot_px: NonNegativeFloat | None = None
    """The largest error after the first entry into the threshold, px."""
    peak_control_mm_s: PositiveFloat | None = None
    overruns: NonNegativeInt | None = None
    period_p99_us: PositiveFloat | None = None
    e2e_latency_p99_ms: NonNegativeFloat | None = None
    stale_ticks: NonNegativeInt | None = None
    lost_commands: NonNegativeInt | None = None
    stop_reason: Literal[STOP_REASONS] | None = None  # type: ignore[valid-type]
    """A case that must fail in a known way: the supervisor stops the run for this
    reason (the run then passes, exit 0, if every other criterion holds too)."""


class SuiteSpec(BaseModel):
    """``[suite]``: how ``hil-bench test`` runs this scenario (docs/testing-a-cell.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    seeds: list[int] = []
    """Run once per seed (empty: the scenario's ``run.seed``)."""
    drivers: list[str] = []
    """Run once per driver name or URI (empty: the scenario's ``run.driver``)."""
