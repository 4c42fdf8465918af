"""The discrete-stability analysis that picks the documented sampling periods."""

import pytest

from hil_bench.adrc import controller_preset
from hil_bench.adrc.stability import assess_period, linearised_eigenvalues, longest_period_s

J_TRUE = ((0.47, 0.1), (0.1, 0.47))


def test_documented_periods_are_stable_and_non_alternating() -> None:
    assert assess_period(controller_preset("table1"), 0.02, J_TRUE).non_alternating
    assert assess_period(controller_preset("experiment"), 0.01, J_TRUE).non_alternating


def test_longest_periods_match_the_figures_in_the_docs() -> None:
    table1 = controller_preset("table1")
    experiment = controller_preset("experiment")
    assert longest_period_s(table1, J_TRUE, resolution_s=5e-4) == pytest.approx(0.0315, abs=1e-3)
    assert longest_period_s(experiment, J_TRUE, resolution_s=5e-4) == pytest.approx(
        0.0135, abs=1e-3
    )
    assert longest_period_s(
        experiment, J_TRUE, non_alternating=False, resolution_s=5e-4
    ) == pytest.approx(0.0235, abs=1e-3)


def test_a_period_past_the_limit_is_reported_unstable() -> None:
    assert not assess_period(controller_preset("experiment"), 0.03, J_TRUE).stable


def test_the_linearised_loop_has_ten_states_for_two_axes() -> None:
    assert linearised_eigenvalues(controller_preset("table1"), 0.02, J_TRUE).shape == (10,)
