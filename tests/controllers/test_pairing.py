"""Axis pairings, and the default pairing of each camera preset over the workspace."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.controllers.pairing import AxisPairing, default_pairing, pairing_from_jacobian
from hil_bench.errors import ConfigError
from hil_bench.vision.camera import CameraModel

# the SCARA's reachable part of the work plane seen by the cameras (mm)
GRID_MM = [
    np.array([x, y, 0.0])
    for x, y in itertools.product(np.linspace(-300, 400, 8), np.linspace(-500, -150, 6))
]

# the workcell camera's view of the SCARA's reach, at the three hand heights of the box:
# every point is 200-560 mm from the J1 axis (the paper circle's range) and in front of
# the base, so within J1 +-105 deg, J2 +-150 deg, and inside the image (docs/camera.md)
WORKCELL_GRID_MM = [
    np.array([x, y, z])
    for x, y, z in itertools.product(
        np.linspace(-250, 250, 11), np.linspace(-550, -200, 8), (-100.0, 0.0, 100.0)
    )
    if 200.0 <= np.hypot(x, y) <= 560.0
]


def test_names_round_trip_and_map_to_robot_velocity() -> None:
    pairing = AxisPairing.from_names("+y", "-x")
    assert pairing.names() == ("+y", "-x")
    assert_allclose(pairing.to_robot_velocity_mm_s(2.0, 3.0), [-3.0, 2.0, 0.0])
    assert pairing.to_controller_mm_s([-3.0, 2.0, 0.0]) == (2.0, 3.0)


def test_pairing_needs_two_different_axes() -> None:
    with pytest.raises(ConfigError):
        AxisPairing(x_axis=1, y_axis=1)


@pytest.mark.parametrize("preset", ["overhead", "paper"])
def test_default_pairing_is_best_and_positive_over_the_workspace(preset: str) -> None:
    cam = CameraModel.from_preset(preset)
    pairing = default_pairing(preset)
    for w in GRID_MM:
        jac = cam.jacobian_px_per_mm(w)
        assert pairing_from_jacobian(jac) == pairing
        gx, gy = pairing.effective_gains_px_per_mm(jac)
        assert gx > 0.0
        assert gy > 0.0


def test_overhead_gains_are_near_the_papers_j_hat() -> None:
    jac = CameraModel.from_preset("overhead").jacobian_px_per_mm([0.0, -225.0, 0.0])
    assert_allclose(jac, [[0.4751, 0.0, 0.0], [0.0, 0.5535, 0.0]], atol=1e-3)


def test_workcell_default_pairing_is_best_and_positive_over_its_workspace() -> None:
    cam = CameraModel.from_preset("workcell")
    pairing = default_pairing("workcell")
    assert pairing.names() == ("+x", "+y")
    assert len(WORKCELL_GRID_MM) > 200
    for w in WORKCELL_GRID_MM:
        assert cam.in_image(cam.project_mm(w))
        jac = cam.jacobian_px_per_mm(w)
        assert pairing_from_jacobian(jac) == pairing
        gx, gy = pairing.effective_gains_px_per_mm(jac)
        assert gx > 0.0
        assert gy > 0.0
