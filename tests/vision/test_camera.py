"""The pinhole model, its pose convention and its OpenGL matrices."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import ConfigError
from hil_bench.vision import gl
from hil_bench.vision.camera import CameraModel, rotation_zyx_deg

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
