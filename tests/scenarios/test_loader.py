"""Scenario files: the shipped ones load, overrides apply, bad fields are named."""

from pathlib import Path

import pytest

from hil_bench.errors import ScenarioError
from hil_bench.scenarios import apply_overrides, list_shipped, load_scenario


def test_the_paper_scenarios_ship_and_load() -> None:
    assert {"paper-static", "paper-circle", "paper-experiment"} <= set(list_shipped())
    static, _ = load_scenario("paper-static")
    assert static.controller.preset == "table1"
    assert static.plant.hand_start_px == (0.0, 0.0)
    assert static.plant.target.kind == "static"
    assert static.plant.target.position_px == (200.0, -100.0)
    assert static.plant.noise.clip_px == 5.0
    circle, _ = load_scenario("paper-circle")
    assert circle.plant.target.kind == "circle"
    experiment, _ = load_scenario("paper-experiment")
    assert experiment.controller.preset == "experiment"
    assert experiment.plant.target.kind == "jumps"
    assert experiment.plant.target.at_samples == [0, 10]
    assert experiment.run.stop_on_threshold


def test_overrides_set_nested_fields_with_toml_values() -> None:
    scenario, _ = load_scenario(
        "paper-static",
        ["controller.period_s=0.01", "run.mode=rendered", "plant.target.position_px=[150, 20]"],
    )
    assert scenario.controller.period_s == 0.01
    assert scenario.run.mode == "rendered"
    assert scenario.plant.target.position_px == (150.0, 20.0)


def test_an_override_without_a_value_is_refused() -> None:
    with pytest.raises(ScenarioError, match="expected FIELD=VALUE"):
        apply_overrides({}, ["controller.period_s"])


def test_a_wrong_field_in_a_file_is_named_with_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(
        'name = "bad"\n[plant]\ntarget = { kind = "static", position_px = [1, 2] }\n'
        "[controller]\nperiod_s = -0.02\n"
    )
    with pytest.raises(ScenarioError, match=r"bad.toml: controller.period_s: .*greater than 0"):
        load_scenario(path)


def test_an_unknown_field_is_refused_by_name(tmp_path: Path) -> None:
    path = tmp_path / "typo.toml"
    path.write_text(
        'name = "typo"\n[plant]\ntarget = { kind = "static", position_px = [1, 2] }\n'
        'camra = "paper"\n'
    )
    with pytest.raises(ScenarioError, match=r"typo.toml: plant.camra: Extra inputs"):
        load_scenario(path)


def test_an_unknown_target_kind_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "kind.toml"
    path.write_text('name = "k"\n[plant]\ntarget = { kind = "spiral" }\n')
    with pytest.raises(ScenarioError, match=r"kind.toml: plant.target"):
        load_scenario(path)


def test_jumps_must_start_at_sample_zero_and_increase(tmp_path: Path) -> None:
    path = tmp_path / "jumps.toml"
    path.write_text(
        'name = "j"\n[plant]\ntarget = { kind = "jumps", '
        "positions_px = [[1, 2], [3, 4]], at_samples = [0, 0] }\n"
    )
    with pytest.raises(ScenarioError, match="strictly increasing"):
        load_scenario(path)


def test_a_pairing_must_use_two_different_robot_axes() -> None:
    with pytest.raises(ScenarioError, match="different robot axes"):
        load_scenario("paper-static", ['controller.pairing={x = "+x", y = "-x"}'])


def test_bad_toml_is_reported_with_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ScenarioError, match=r"broken.toml: not valid TOML"):
        load_scenario(path)


def test_an_unknown_scenario_name_lists_the_shipped_ones() -> None:
    with pytest.raises(ScenarioError, match="paper-static"):
        load_scenario("paper-nothing")


def test_an_unknown_plant_dynamics_is_refused_by_name() -> None:
    with pytest.raises(ScenarioError, match="dynamics"):
        load_scenario("paper-static", ["plant.dynamics=rigid"])


# -- camera tables ----------------------------------------------------------------------------
_CAMERA_FILE = """
name = "tilted"
[plant]
target = { kind = "static", position_px = [60.0, -40.0] }
[plant.camera]
preset = "workcell"
tilt_x_deg = 30.0
roll_deg = 90.0
"""


def test_a_camera_table_loads_and_round_trips_through_dump_and_set(tmp_path: Path) -> None:
    from hil_bench.scenarios.schema import Scenario

    path = tmp_path / "tilted.toml"
    path.write_text(_CAMERA_FILE, encoding="utf-8")
    scenario, _ = load_scenario(str(path))
    camera = scenario.plant.camera_model()
    again = Scenario.model_validate(scenario.model_dump(mode="json"))
    assert again.plant.camera_model() == camera
    assert again.plant.camera_model().rotation.tolist() == camera.rotation.tolist()
    # the same camera from the shipped preset, field by field on the command line
    set_by_hand, _ = load_scenario(
        "paper-static", ["plant.camera.tilt_x_deg=30", "plant.camera.roll_deg=90"]
    )
    assert set_by_hand.plant.camera_model() == camera
    turned, _ = load_scenario(str(path), ["plant.camera.roll_deg=180"])
    assert turned.plant.camera_model() != camera


def test_the_look_at_form_and_the_euler_form_describe_the_same_camera() -> None:
    look, _ = load_scenario(
        "paper-static",
        ["plant.camera={eye_mm=[0.0, -380.0, 1000.0], target_mm=[0.0, -380.0, 0.0]}"],
    )
    preset, _ = load_scenario("paper-static", ['plant.camera="workcell"'])
    a, b = look.plant.camera_model(), preset.plant.camera_model()
    for point in ((0.0, -380.0, 0.0), (120.0, -300.0, 20.0)):
        assert a.project_point_mm(point) == pytest.approx(b.project_point_mm(point), abs=1e-9)


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("plant.camera.tilt_x_deg=95", "tilt_x_deg/tilt_y_deg: the camera does not look at"),
        ("plant.camera={eye_mm=[0, -380, 1000], target_mm=[0, -380, 2000]}", "the pose:"),
        ('plant.camera={preset = "workcell", theta_deg = 180}', "not above it"),
        ("plant.camera={eye_mm=[0, 0, 100]}", "eye_mm and target_mm go together"),
        ("plant.camera={psi_deg=0}", "missing: theta_deg, phi_deg, t_mm"),
        ('plant.camera.tilt_x_deg="a"', "tilt_x_deg: Input should be a valid number"),
        ("plant.camera.zoom=2", "zoom: Extra inputs are not permitted"),
        ('plant.camera="fisheye"', "unknown camera preset 'fisheye'"),
    ],
)
def test_a_camera_that_cannot_see_the_work_plane_is_refused_at_load_naming_the_field(
    override: str, named: str
) -> None:
    with pytest.raises(ScenarioError, match=r"plant\.camera") as info:
        load_scenario("paper-static", [override])
    assert named in str(info.value)
    assert "\n" not in str(info.value).strip()  # one line


def test_a_camera_field_can_be_set_on_a_scenario_that_leaves_the_camera_out(
    tmp_path: Path,
) -> None:
    path = tmp_path / "bare.toml"
    path.write_text(
        'name = "bare"\n[plant]\ntarget = { kind = "static", position_px = [10.0, 0.0] }\n',
        encoding="utf-8",
    )
    scenario, _ = load_scenario(str(path), ["plant.camera.roll_deg=90"])
    preset, _ = load_scenario("paper-static", ["plant.camera.roll_deg=90"])
    assert scenario.plant.camera_model() == preset.plant.camera_model()  # the default preset


def test_a_decoupling_takes_the_place_of_a_given_pairing() -> None:
    for pairing in ('"preset"', '{x="+x", y="+y"}'):
        with pytest.raises(ScenarioError, match="takes the place of a pairing"):
            load_scenario(
                "paper-static", [f"controller.pairing={pairing}", 'controller.decouple="probe"']
            )
    decoupled, _ = load_scenario("paper-static", ['controller.decouple="probe"'])
    assert decoupled.probes


def test_j_hat_from_the_probe_needs_the_probe() -> None:
    with pytest.raises(ScenarioError, match=r"j_hat = .probe. needs the probe"):
        load_scenario("paper-static", ['controller.pairing="preset"', 'controller.j_hat="probe"'])
    probed, _ = load_scenario("paper-static", ['controller.j_hat="probe"'])
    assert probed.probes  # every scenario probes by default, so it may


def test_the_old_auto_pairing_is_refused_saying_what_replaced_it() -> None:
    with pytest.raises(ScenarioError, match=r'"auto" is no longer a pairing: the probe'):
        load_scenario("paper-static", ['controller.pairing="auto"'])
