"""Run-log rows: where the logged truth comes from."""

from __future__ import annotations

import math

import pytest

from drivers.types import Observation, Truth
from hil_bench.adrc.presets import controller_preset
from hil_bench.controllers import AxisPairing
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.runner.controller import EyeHandController
from hil_bench.runner.rows import RowBuilder
from hil_bench.runtime.loop import Tick, TickOutcome
from hil_bench.runtime.timing import TickTiming

_TIMING = TickTiming(0.0, math.nan, math.nan, math.nan, 1e-5, 0.0, 1e-6, 1e-6, 1e-5, 0)
_TICK = Tick(0, 0, 0.0, 0.02, 0.02)


def _row(truth: Truth) -> dict[str, object]:
    controller = EyeHandController(AdrcLaw(controller_preset("table1"), 0.02), 0.02, AxisPairing())
    obs = Observation(seq=0, stamp_s=0.0, hand_px=(10.0, 0.0), target_px=(100.4, -0.3), truth=truth)
    return RowBuilder(controller).row(TickOutcome(_TICK, obs, None, _TIMING, final=True))


def test_the_true_target_is_logged_from_the_truth_not_from_the_detection() -> None:
    truth = Truth(
        (10.0, 0.0),
        ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        (0.0, 0.0, 0.0),
        target_px_true=(100.0, 0.0),
    )
    row = _row(truth)
    assert (row["ref_x_px"], row["ref_y_px"]) == (100.4, -0.3)  # what the camera measured
    assert (row["true_ref_x_px"], row["true_ref_y_px"]) == (100.0, 0.0)
    assert row["true_error_px"] == pytest.approx(90.0)


def test_without_a_true_target_the_measured_one_stands_in() -> None:
    truth = Truth((10.0, 0.0), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), (0.0, 0.0, 0.0))
    row = _row(truth)
    assert (row["true_ref_x_px"], row["true_ref_y_px"]) == (100.4, -0.3)
    assert row["true_error_px"] == pytest.approx(math.dist((10.0, 0.0), (100.4, -0.3)))
