"""The ideal image-space plant refuses bad input with the project's errors, not bare ValueError."""

from __future__ import annotations

import math

import pytest

from hil_bench.errors import ConfigError, LimitError
from hil_bench.ideal_plant import IdealImagePlant

J = ((0.8, 0.1), (-0.1, 0.6))


@pytest.mark.parametrize(
    "j",
    [((1.0, 0.0),), ((1.0, 0.0), (0.0,)), ((1.0, 0.0), (0.0, 1.0, 0.0)), ((math.nan, 0.0), (0, 1))],
)
def test_a_jacobian_that_is_not_2x2_finite_is_a_config_error(j: tuple[tuple[float, ...]]) -> None:
    with pytest.raises(ConfigError, match="j_px_per_mm"):
        IdealImagePlant(j)


@pytest.mark.parametrize("clip", [-1.0, math.inf, math.nan])
def test_a_negative_or_non_finite_noise_clip_is_a_config_error(clip: float) -> None:
    with pytest.raises(ConfigError, match="noise_clip_px_s"):
        IdealImagePlant(J, noise_clip_px_s=clip)


def test_a_start_that_is_not_finite_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="p0_px"):
        IdealImagePlant(J, (math.inf, 0.0))


@pytest.mark.parametrize("u", [(math.nan, 0.0), (0.0, -math.inf), (1.0,)])
def test_a_control_that_is_not_two_finite_numbers_is_refused_and_moves_nothing(
    u: tuple[float, ...],
) -> None:
    plant = IdealImagePlant(J, (3.0, 4.0))
    with pytest.raises(LimitError, match="u_mm_s"):
        plant.step(u, 0.02)  # type: ignore[arg-type]
    assert plant.p_px == [3.0, 4.0]


@pytest.mark.parametrize("h", [0.0, -0.02, math.nan, math.inf])
def test_a_period_that_is_not_finite_and_positive_is_a_config_error(h: float) -> None:
    plant = IdealImagePlant(J)
    with pytest.raises(ConfigError, match="h = "):
        plant.step((1.0, 0.0), h)
    assert plant.p_px == [0.0, 0.0]


def test_a_good_step_is_exact() -> None:
    plant = IdealImagePlant(J, (1.0, 2.0))
    assert plant.step((10.0, 5.0), 0.5) == pytest.approx((1.0 + 0.5 * 8.5, 2.0 + 0.5 * 2.0))
