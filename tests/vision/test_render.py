"""Rendered-and-detected positions agree with the analytic projection."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterator

import numpy as np
import pybullet
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import FeatureNotFoundError
from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.targets import StaticTarget
from hil_bench.scenarios import load_scenario
from hil_bench.scenarios.plant import plant_config_from_scenario
from hil_bench.vision.camera import CameraModel
from hil_bench.vision.detect import HAND_MARKER, TARGET, detect_feature_px
from hil_bench.vision.render import BACKGROUND_RGB, WINDOWED_MAX_SHARE, Renderer
from hil_bench.vision.windows import area_px


@pytest.fixture(scope="module")
def plant() -> Iterator[Plant]:
    with Plant(PlantConfig(noise_sigma_px=0.0)) as p:
        yield p


def test_frame_has_camera_shape_and_dtype(plant: Plant) -> None:
    frame = plant.render_frame()
    assert frame.shape == (512, 582, 3)
    assert frame.dtype == np.uint8


def test_rendered_positions_agree_with_analytic_within_one_px_over_a_grid(plant: Plant) -> None:
    for x_mm, y_mm in itertools.product((-250.0, 100.0, 300.0), (-420.0, -300.0, -180.0)):
        plant.reset_hand_mm([x_mm, y_mm, 0.0])
        plant.set_target_path(StaticTarget((0.4 * x_mm + 30.0, -0.3 * y_mm - 60.0)))
        rendered = plant.observe("rendered")
        analytic = plant.observe("analytic")
        assert_allclose(rendered.hand_px, analytic.hand_px, atol=1.0)
        assert_allclose(rendered.target_px, analytic.target_px, atol=1.0)


def test_a_rendered_target_outside_the_image_is_not_found_and_the_hand_still_is(
    plant: Plant,
) -> None:
    plant.reset_hand_mm([0.0, -225.0, 0.0])
    plant.set_target_path(StaticTarget((400.0, 0.0)))
    seen = plant.observe("rendered")
    assert seen.target_px is None
    assert seen.hand_px is not None


@pytest.mark.parametrize("target_px", [(200.0, -100.0), (-150.0, 120.0), (100.0, 100.0)])
def test_the_detected_target_has_no_off_axis_bias(target_px: tuple[float, float]) -> None:
    # a thick target shows a side face off-axis and its detected centre moves (0.49 px
    # at (200, -100) with a 2 mm tile); the plant's printed marker does not
    with Plant(
        PlantConfig(
            camera=CameraModel.from_preset("workcell"),
            noise_sigma_px=0.0,
            target=StaticTarget(target_px),
        )
    ) as workcell:
        workcell.reset_hand_px((-150.0, 150.0) if target_px[0] > 0 else (150.0, -150.0))
        rendered = workcell.observe("rendered")
        assert_allclose(rendered.target_px, target_px, atol=0.05)


@pytest.mark.parametrize(
    "camera",
    [
        dataclasses.replace(CameraModel.from_preset("workcell"), mirrored=True),
        CameraModel.from_preset("workcell").rolled(90.0),
        CameraModel.from_preset("workcell").orbited(30.0, 0.0).rolled(200.0),
    ],
    ids=["mirrored", "rolled-90", "tilted-30-rolled-200"],
)
def test_a_mirrored_rolled_or_tilted_camera_renders_what_it_projects(camera: CameraModel) -> None:
    with Plant(
        PlantConfig(camera=camera, noise_sigma_px=0.0, target=StaticTarget((60.0, -40.0)))
    ) as p:
        p.reset_hand_px((-80.0, 50.0))
        rendered, analytic = p.observe("rendered"), p.observe("analytic")
        assert_allclose(rendered.hand_px, analytic.hand_px, atol=1.0)
        assert_allclose(rendered.target_px, analytic.target_px, atol=1.0)


_CAMERAS = {
    "workcell": CameraModel.from_preset("workcell"),
    "paper": CameraModel.from_preset("paper"),
    "mirrored-rolled-30": dataclasses.replace(
        CameraModel.from_preset("workcell"), mirrored=True
    ).rolled(30.0),
    "tilted": CameraModel.from_preset("workcell").orbited(20.0, -15.0),
}


def _assert_the_same_but_at_ties(windowed: np.ndarray, whole: np.ndarray) -> None:
    """At most a few pixels differ, each showing a colour the whole frame has (another
    surface's, at an edge or an equal-depth tie: nothing new), and both markers are
    found at the same place within 0.05 px."""
    differ = np.argwhere((windowed != whole).any(axis=2))
    assert len(differ) <= 12, len(differ)
    colours = {tuple(c) for c in np.unique(whole.reshape(-1, 3), axis=0)}
    for row, col in differ:
        assert tuple(windowed[row, col]) in colours, (row, col)
    for feature, occluder in ((HAND_MARKER, None), (TARGET, HAND_MARKER)):
        try:
            expected = detect_feature_px(whole, feature, occluder)
        except FeatureNotFoundError:
            with pytest.raises(FeatureNotFoundError):
                detect_feature_px(windowed, feature, occluder)
            continue
        assert_allclose(detect_feature_px(windowed, feature, occluder), expected, atol=0.05)


@pytest.mark.parametrize("render_robot", [True, False], ids=["robot", "markers-only"])
@pytest.mark.parametrize("name", list(_CAMERAS))
def test_a_frame_rendered_in_windows_is_the_whole_frame_but_at_ties(
    name: str, render_robot: bool
) -> None:
    camera = _CAMERAS[name]
    target = StaticTarget((60.0, -40.0))
    with Plant(
        PlantConfig(camera=camera, noise_sigma_px=0.0, render_robot=render_robot, target=target)
    ) as plant:
        world = plant._world
        whole = Renderer(camera, world.client_id, windowed=False)
        windowed = Renderer(camera, world.client_id)
        rng = np.random.default_rng(11)
        low = np.maximum(world.joints.lower, -3.0)
        high = np.minimum(world.joints.upper, 3.0)
        shares = []
        for k in range(12):
            world.set_joint_positions(rng.uniform(low, high))
            world.sync_marker()
            _assert_the_same_but_at_ties(windowed.render(), whole.render())
            assert windowed.last_windows is not None, k
            shares.append(sum(area_px(w) for w in windowed.last_windows) / (582 * 512))
        assert whole.last_windows is None
        assert max(shares) <= WINDOWED_MAX_SHARE
        assert np.median(shares) < (0.3 if render_robot else 0.02)  # it asked for less


def test_a_tie_between_the_quill_and_the_target_differs_by_a_few_pixels_at_most() -> None:
    """paper-static's rendered run, sample 273: the quill's foot over the target tile,
    where the windowed frame differed from the whole one in 2 pixels (float32 ties,
    benchmarks/windowed_render_ties.py) when this test was written."""
    scenario, path = load_scenario("paper-static", ["run.mode=rendered"])
    with Plant(plant_config_from_scenario(scenario, path.parent)) as plant:
        world = plant._world
        world.set_joint_positions([-0.7711988125109128, -0.710568508319522, 0.105, 0.0])
        world.sync_marker()
        whole = Renderer(plant.camera, world.client_id, windowed=False).render()
        windowed = Renderer(plant.camera, world.client_id).render()
        _assert_the_same_but_at_ties(windowed, whole)


def test_the_background_is_the_renderers_clear_colour(plant: Plant) -> None:
    whole = Renderer(plant.camera, plant._world.client_id, windowed=False)
    frame = whole.render()
    assert tuple(frame[0, 0]) == BACKGROUND_RGB
    assert tuple(frame[-1, -1]) == BACKGROUND_RGB


def test_a_shape_behind_the_camera_makes_the_whole_frame_render(plant: Plant) -> None:
    world = plant._world
    camera = plant.camera
    behind_m = (camera.position_mm + 200.0 * camera.rotation[2] * -1.0) / 1000.0
    shape = pybullet.createVisualShape(
        pybullet.GEOM_SPHERE, radius=0.01, physicsClientId=world.client_id
    )
    body = pybullet.createMultiBody(
        baseMass=0.0,
        baseVisualShapeIndex=shape,
        basePosition=list(behind_m),
        physicsClientId=world.client_id,
    )
    try:
        renderer = Renderer(camera, world.client_id)
        renderer.render()
        assert renderer.last_windows is None
    finally:
        pybullet.removeBody(body, physicsClientId=world.client_id)
