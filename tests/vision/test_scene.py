"""Boxes around a PyBullet client's drawn shapes, in world mm."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pybullet_data
import pytest
from numpy.testing import assert_allclose

from hil_bench.vision.scene import visual_corners_mm


@pytest.fixture
def client() -> Iterator[int]:
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(physicsClientId=cid)


def _body(cid: int, shape: int, position_m: list[float], orientation: list[float]) -> int:
    body: int = p.createMultiBody(
        baseMass=0.0,
        baseVisualShapeIndex=shape,
        basePosition=position_m,
        baseOrientation=orientation,
        physicsClientId=cid,
    )
    return body


def test_a_box_gives_its_own_corners_at_its_pose(client: int) -> None:
    box = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.1, 0.02, 0.01], physicsClientId=client)
    turn = p.getQuaternionFromEuler([0.0, 0.0, math.pi / 2])
    _body(client, box, [0.5, 0.0, 0.2], list(turn))
    corners = visual_corners_mm(client)
    assert corners is not None
    assert corners.shape == (1, 8, 3)
    # turned 90 deg about z: its long side now along y
    assert_allclose(corners[0].min(axis=0), [480.0, -100.0, 190.0], atol=1e-6)
    assert_allclose(corners[0].max(axis=0), [520.0, 100.0, 210.0], atol=1e-6)


def test_a_sphere_gives_the_cube_around_it(client: int) -> None:
    sphere = p.createVisualShape(p.GEOM_SPHERE, radius=0.015, physicsClientId=client)
    _body(client, sphere, [0.0, -0.3, 0.0], [0, 0, 0, 1])
    corners = visual_corners_mm(client)
    assert corners is not None
    assert_allclose(corners[0].min(axis=0), [-15.0, -315.0, -15.0], atol=1e-6)
    assert_allclose(corners[0].max(axis=0), [15.0, -285.0, 15.0], atol=1e-6)


def test_a_hidden_shape_is_left_out(client: int) -> None:
    sphere = p.createVisualShape(p.GEOM_SPHERE, radius=0.015, physicsClientId=client)
    body = _body(client, sphere, [0.0, 0.0, 0.0], [0, 0, 0, 1])
    p.changeVisualShape(body, -1, rgbaColor=[0, 0, 0, 0], physicsClientId=client)
    corners = visual_corners_mm(client)
    assert corners is not None
    assert corners.shape == (0, 8, 3)


def test_a_mesh_cannot_be_bounded_here(client: int) -> None:
    mesh = p.createVisualShape(
        p.GEOM_MESH, fileName=f"{pybullet_data.getDataPath()}/cube.obj", physicsClientId=client
    )
    _body(client, mesh, [0.0, 0.0, 0.0], [0, 0, 0, 1])
    assert visual_corners_mm(client) is None


def test_a_links_shapes_follow_its_joint(client: int) -> None:
    from robots import robot_description

    desc = robot_description("scara_604s")
    robot = p.loadURDF(str(desc.urdf_path), useFixedBase=True, physicsClientId=client)
    before = visual_corners_mm(client)
    p.resetJointState(robot, 0, 1.0, physicsClientId=client)
    after = visual_corners_mm(client)
    assert before is not None
    assert after is not None
    assert_allclose(after[0], before[0])  # the base's shapes do not move
    assert np.abs(after[-1] - before[-1]).max() > 50.0  # the hand's moved (mm)
