"""The pinhole model, its pose convention and its OpenGL matrices."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import ConfigError
from hil_bench.vision import gl
from hil_bench.vision.camera import CameraModel, euler_zyx_deg, rotation_zyx_deg

FX = 6.0 / (4.9 / 582)
FY = 6.0 / (3.7 / 512)


def test_overhead_projection_matches_hand_computed_pinhole_values() -> None:
    cam = CameraModel.from_preset("overhead")
    # R = Rx(180): (100, -125, 0) -> (100, 125, 0) + T (0, -225, 1500) = (100, -100, 1500)
    p_px = cam.project_mm([100.0, -125.0, 0.0])
    assert_allclose(p_px, [FX * 100 / 1500, FY * 100 / 1500], atol=1e-9)


def test_workcell_looks_straight_down_at_the_middle_of_the_scara_reach() -> None:
    cam = CameraModel.from_preset("workcell")
    look_at_mm = [0.0, -380.0, 0.0]
    assert_allclose(cam.position_mm, [0.0, -380.0, 1000.0], atol=1e-9)
    assert_allclose(cam.project_mm(look_at_mm), [0.0, 0.0], atol=1e-9)
    # straight down from 1000 mm: J = diag(fx, fy) / 1000 on the work plane
    assert_allclose(
        cam.jacobian_px_per_mm(look_at_mm), [[0.713, 0.0, 0.0], [0.0, 0.830, 0.0]], atol=1e-3
    )


def test_paper_preset_puts_base_origin_at_t_over_depth() -> None:
    cam = CameraModel.from_preset("paper")
    assert_allclose(cam.project_mm(np.zeros(3)), [FX * 40 / 1500, -FY * 10 / 1500], atol=1e-9)


def test_project_accepts_single_point_and_batch() -> None:
    cam = CameraModel.from_preset("paper")
    pts = np.array([[0.0, 0.0, 0.0], [300.0, -100.0, 50.0]])
    batch = cam.project_mm(pts)
    assert batch.shape == (2, 2)
    assert_allclose(cam.project_mm(pts[1]), batch[1], atol=1e-12)


def test_point_behind_camera_projects_to_nan() -> None:
    cam = CameraModel.from_preset("overhead")
    assert np.all(np.isnan(cam.project_mm([0.0, -225.0, 2000.0])))


@pytest.mark.parametrize("preset", ["paper", "overhead"])
def test_backproject_inverts_projection_on_a_plane(preset: str) -> None:
    cam = CameraModel.from_preset(preset)
    for p_px in ([0.0, 0.0], [120.5, -80.25], [-250.0, 200.0]):
        point = cam.backproject_px(p_px, plane_z_mm=-30.0)
        assert_allclose(point[2], -30.0, atol=1e-9)
        assert_allclose(cam.project_mm(point), p_px, atol=1e-7)


def test_backproject_rejects_plane_behind_camera() -> None:
    with pytest.raises(ConfigError):
        CameraModel.from_preset("overhead").backproject_px([0.0, 0.0], plane_z_mm=3000.0)


@pytest.mark.parametrize("preset", ["paper", "overhead"])
def test_analytic_jacobian_matches_finite_differences(preset: str) -> None:
    cam = CameraModel.from_preset(preset)
    w = np.array([250.0, -180.0, 40.0])
    fd = np.zeros((2, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1e-3
        fd[:, i] = (cam.project_mm(w + e) - cam.project_mm(w - e)) / 2e-3
    assert_allclose(cam.jacobian_px_per_mm(w), fd, atol=1e-7)


def test_zyx_rotation_is_z_then_y_then_x() -> None:
    r = rotation_zyx_deg(90.0, 0.0, 0.0)
    assert_allclose(r @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
    r = rotation_zyx_deg(0.0, 0.0, 180.0)
    assert_allclose(r, np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_unknown_preset_is_a_config_error() -> None:
    with pytest.raises(ConfigError):
        CameraModel.from_preset("fisheye")


@pytest.mark.parametrize("preset", ["paper", "overhead"])
def test_gl_matrices_map_a_point_to_its_ndc(preset: str) -> None:
    cam = CameraModel.from_preset(preset)
    w_mm = np.array([200.0, -150.0, 20.0])
    view = np.array(gl.view_matrix(cam)).reshape(4, 4).T
    proj = np.array(gl.projection_matrix(cam, 100.0, 5000.0)).reshape(4, 4).T
    clip = proj @ view @ np.append(w_mm / 1000.0, 1.0)
    ndc = clip[:2] / clip[3]
    p_px = cam.project_mm(w_mm)
    # the half-pixel terms shift NDC by one pixel's half width: see hil_bench.vision.gl
    size = np.array([cam.width_px, cam.height_px], dtype=float)
    expected = 2.0 * p_px / size - 1.0 / size
    assert_allclose(ndc, expected, atol=1e-9)


# -- other ways to give a pose -----------------------------------------------------------------
@pytest.mark.parametrize(
    "angles",
    [(10.0, 20.0, 30.0), (80.0, -70.0, -160.0), (-45.0, 89.9, 10.0), (0.0, 90.0, 35.0),
     (0.0, -90.0, -120.0), (30.0, 90.0, 0.0)],
)  # fmt: skip
def test_euler_angles_are_recovered_from_the_rotation(angles: tuple[float, float, float]) -> None:
    rotation = rotation_zyx_deg(*angles)
    np.testing.assert_allclose(rotation_zyx_deg(*euler_zyx_deg(rotation)), rotation, atol=1e-9)


def test_looking_at_puts_the_target_at_the_image_centre_with_up_up_the_image() -> None:
    cam = CameraModel().looking_at((300.0, -200.0, 900.0), (0.0, -380.0, 0.0), up=(0, 1, 0))
    np.testing.assert_allclose(cam.project_point_mm((0.0, -380.0, 0.0)), (0.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(cam.position_mm, (300.0, -200.0, 900.0), atol=1e-9)
    above = cam.project_point_mm((0.0, -330.0, 0.0))  # +y of the work frame
    assert above[1] > 0.0  # ... is up the image


def test_a_rolled_camera_turns_the_image_about_its_centre_and_stays_in_place() -> None:
    cam = CameraModel.from_preset("workcell")
    point = (100.0, -380.0, 0.0)
    x_px, _ = cam.project_point_mm(point)
    rolled = cam.rolled(90.0)
    np.testing.assert_allclose(rolled.position_mm, cam.position_mm, atol=1e-9)
    rx, ry = rolled.project_point_mm(point)
    assert abs(rx) < 1e-9
    assert ry == pytest.approx(x_px * cam.fy_px / cam.fx_px)  # a quarter turn, in px
    np.testing.assert_allclose(cam.rolled(180.0).project_point_mm(point), (-x_px, 0.0), atol=1e-9)


def test_an_orbited_camera_keeps_looking_at_the_same_work_plane_point() -> None:
    cam = CameraModel.from_preset("workcell")
    tilted = cam.orbited(30.0, 15.0, plane_z_mm=0.0)
    np.testing.assert_allclose(tilted.project_point_mm((0.0, -380.0, 0.0)), (0.0, 0.0), atol=1e-9)
    distance = np.linalg.norm(tilted.position_mm - np.array([0.0, -380.0, 0.0]))
    assert distance == pytest.approx(1000.0)  # the same distance, from another angle
    axis = tilted.rotation[2]  # the optical axis in the work frame
    assert math.degrees(math.acos(-axis[2])) == pytest.approx(
        math.degrees(math.acos(math.cos(math.radians(30)) * math.cos(math.radians(15))))
    )


def test_a_mirrored_camera_flips_image_x_in_projection_jacobian_and_ray() -> None:
    cam = CameraModel.from_preset("workcell")
    mirror = dataclasses.replace(cam, mirrored=True)
    point = (40.0, -350.0, 10.0)
    (x, y), (mx, my) = cam.project_point_mm(point), mirror.project_point_mm(point)
    assert (mx, my) == pytest.approx((-x, y))
    j, mj = cam.jacobian_px_per_mm(point), mirror.jacobian_px_per_mm(point)
    np.testing.assert_allclose(mj, [-j[0], j[1]])
    np.testing.assert_allclose(mirror.backproject_px((mx, my), 10.0), point, atol=1e-9)
