"""Runs with a camera given as a table: the plant sees through it, the controller is told
nothing about it but the pairing the scenario gives."""

from __future__ import annotations

from pathlib import Path

import pytest

from hil_bench.errors import ScenarioError
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario


def test_a_camera_turned_half_way_round_converges_with_the_matching_pairing(
    tmp_path: Path,
) -> None:
    scenario, path = load_scenario(
        "paper-static",
        [
            "plant.camera.roll_deg=180",
            'controller.pairing={x = "-x", y = "-y"}',
        ],
    )
    result = run_scenario(scenario, tmp_path / "r", base_dir=path.parent, figures=False)
    assert result.summary.final_error_px < 10.0
    assert result.exit_code == 0


def test_a_camera_table_with_the_preset_pairing_is_refused_before_the_run(
    tmp_path: Path,
) -> None:
    scenario, path = load_scenario(
        "paper-static", ["plant.camera.roll_deg=90", 'controller.pairing="preset"']
    )
    with pytest.raises(
        ScenarioError, match=r"controller\.pairing = .preset.: .*plant\.camera is a table"
    ):
        run_scenario(scenario, tmp_path / "r", base_dir=path.parent, figures=False)
    assert not (tmp_path / "r").exists()


def test_a_camera_table_without_a_pairing_probes_for_its_directions(tmp_path: Path) -> None:
    # Table I, no pairing given, the camera turned half-way round: calibration-free
    scenario, path = load_scenario("paper-static", ["plant.camera.roll_deg=180"])
    assert scenario.probes
    result = run_scenario(scenario, tmp_path / "r", base_dir=path.parent, figures=False)
    assert result.stop is None
    assert result.summary.final_error_px < 2.0
    preset, _ = load_scenario("paper-static")
    assert preset.probes  # a camera preset probes too: its worked-out pairing is calibration
    fallback, _ = load_scenario("paper-static", ['controller.pairing="preset"'])
    assert not fallback.probes
