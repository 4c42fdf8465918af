"""Parameter checks, presets from code and from a configuration file."""

import math
from pathlib import Path

import pytest

from hil_bench.adrc import AxisADRC, AxisParams, ImageSpaceADRC, controller_preset, load_presets
from hil_bench.errors import ConfigError, ParameterError

TABLE1 = controller_preset("table1").x


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("td_alpha", 0.0),
        ("td_alpha", 1.0),
        ("eso_alpha1", -0.1),
        ("eso_alpha2", 1.2),
        ("nlsef_alpha", math.nan),
        ("td_delta_px", 0.0),
        ("eso_delta1_px", -1.0),
        ("eso_delta2_px", math.inf),
        ("nlsef_delta_px", 0.0),
        ("td_r", 0.0),
        ("eso_b1", -5.0),
        ("eso_b2", math.nan),
        ("nlsef_k0", 0.0),
        ("j_hat_px_per_mm", 0.0),
        ("j_hat_px_per_mm", math.nan),
        ("u_max_mm_s", 0.0),
    ],
)
def test_a_bad_parameter_is_refused_with_its_name(field: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"^{field} ="):
        TABLE1.replace(**{field: value})


@pytest.mark.parametrize("h", [0.0, -0.01, math.nan, math.inf])
def test_a_bad_sampling_period_is_refused_when_the_controller_is_built(h: float) -> None:
    with pytest.raises(ParameterError, match=r"^h ="):
        AxisADRC(TABLE1, h)
    with pytest.raises(ParameterError, match=r"^h ="):
        ImageSpaceADRC(controller_preset("table1"), h)


def test_a_negative_j_hat_is_allowed_for_an_axis_paired_with_opposite_sign() -> None:
    assert TABLE1.replace(j_hat_px_per_mm=-0.9).j_hat_px_per_mm == -0.9


def test_presets_hold_the_values_of_tables_one_to_three() -> None:
    table1 = controller_preset("table1")
    assert table1.x == table1.y
    assert (table1.x.td_alpha, table1.x.td_delta_px, table1.x.td_r) == (0.5, 0.1, 10.0)
    assert (table1.x.eso_b1, table1.x.eso_b2, table1.x.nlsef_k0) == (10.0, 60.0, 30.0)
    experiment = controller_preset("experiment")
    assert (experiment.x.td_r, experiment.x.nlsef_k0, experiment.x.j_hat_px_per_mm) == (
        130.0,
        400.0,
        0.4,
    )
    assert (experiment.y.eso_b1, experiment.y.eso_b2, experiment.y.nlsef_delta_px) == (
        150.0,
        200.0,
        8.0,
    )
    assert experiment.y.j_hat_px_per_mm == 0.6


def test_presets_load_from_a_user_file_with_base_and_overrides(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('[controller.faster]\nx = { base = "table1", nlsef_k0 = 60.0 }\ny = "table3"\n')
    library = load_presets(path)
    faster = library.controller("faster")
    assert faster.x == TABLE1.replace(nlsef_k0=60.0)
    assert faster.y == library.axis("table3")
    assert "table1" in library.controllers  # the shipped ones stay


def test_a_user_preset_with_a_bad_value_names_file_table_and_field(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text('[controller.c]\nx = { base = "table1", eso_alpha1 = 2.0 }\ny = "table1"\n')
    with pytest.raises(ParameterError, match=r"bad.toml: controller.c.x.eso_alpha1 = 2.0"):
        load_presets(path)


def test_a_user_preset_with_an_unknown_field_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "typo.toml"
    path.write_text('[axis.a]\nbase = "table1"\ntd_rr = 3.0\n')
    with pytest.raises(ParameterError, match=r"axis.a.td_rr"):
        load_presets(path)


def test_an_unknown_preset_name_lists_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="known: experiment, table1"):
        controller_preset("table9")


def test_axis_params_from_mapping_requires_every_field() -> None:
    values = TABLE1.to_dict()
    del values["eso_b2"]
    with pytest.raises(ParameterError, match="eso_b2"):
        AxisParams.from_mapping(values)
