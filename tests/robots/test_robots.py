"""The robot descriptions and their URDFs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from numpy.testing import assert_allclose

import robots
from hil_bench.errors import ConfigError
from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.world import RobotWorld
from robots import robot_description, robot_names


def test_shipped_robots_are_listed() -> None:
    assert {"scara_604s", "kuka_iiwa"} <= set(robot_names())


@pytest.mark.parametrize("name", ["scara_604s", "kuka_iiwa"])
def test_description_loads_and_urdf_has_its_joints(name: str) -> None:
    desc = robot_description(name)
    assert desc.urdf_path.is_file()
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(desc.urdf_path), useFixedBase=True, physicsClientId=cid)
        names = {
            p.getJointInfo(body, j, physicsClientId=cid)[1].decode()
            for j in range(p.getNumJoints(body, physicsClientId=cid))
        }
    finally:
        p.disconnect(physicsClientId=cid)
    assert set(desc.joints) <= names


def test_unknown_robot_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown robot"):
        robot_description("puma_560")


def test_scara_link_lengths_give_600_mm_reach() -> None:
    with Plant(PlantConfig(robot="scara_604s")) as plant:
        plant._world.set_joint_positions(np.array([0.0, 0.0, 0.105, 0.0]))
        assert_allclose(np.array(plant.hand_position_mm()), [600.0, 0.0, 0.0], atol=1e-6)


def test_kuka_moves_the_hand_as_commanded() -> None:
    # the iiwa's hand orientation is free, so its own links can hide the marker from
    # above: render the marker and target only
    with Plant(PlantConfig(robot="kuka_iiwa", render_robot=False)) as plant:
        plant.reset_hand_mm([100.0, -250.0, 0.0])
        start = np.array(plant.hand_position_mm())
        for _ in range(10):
            np.array(plant.apply_velocity([60.0, -40.0, 20.0], 4 / 240))
        # the iiwa, its rates resolved once per period, tracks within ~7 % (both dynamics)
        assert_allclose(np.array(plant.hand_position_mm()) - start, [10.0, -6.667, 3.333], atol=0.5)
        obs = plant.observe("rendered")
        assert_allclose(np.subtract(obs.hand_px, obs.noise_px), obs.hand_true_px, atol=1.0)


def test_a_joint_without_limits_is_unbounded_not_pinned(tmp_path: Path) -> None:
    scara = robot_description("scara_604s")
    text = (
        scara.urdf_path.read_text(encoding="utf-8")
        .replace(
            '<joint name="joint4_roll" type="revolute">',
            '<joint name="joint4_roll" type="continuous">',
        )
        .replace(
            '<limit lower="-6.2832" upper="6.2832" velocity="20.94" effort="100"/>',
            '<limit velocity="20.94" effort="100"/>',
        )
    )
    urdf = tmp_path / "scara_continuous.urdf"
    urdf.write_text(text, encoding="utf-8")
    world = RobotWorld(dataclasses.replace(scara, urdf_path=urdf), 1 / 240, gravity=False)
    try:
        assert world.joints.lower[3] == -np.inf
        assert world.joints.upper[3] == np.inf
        assert np.all(np.isfinite(world.joints.lower[:3]))
    finally:
        world.close()


def test_each_joint_s_unit_comes_from_its_urdf_type() -> None:
    assert robot_description("scara_604s").joint_units == ("rad", "rad", "m", "rad")
    assert set(robot_description("kuka_iiwa").joint_units) == {"rad"}


def test_a_driven_joint_that_the_urdf_fixes_is_refused_by_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scara = robot_description("scara_604s")
    (tmp_path / "scara_604s.toml").write_text(
        (robots.ROBOTS_DIR / "scara_604s.toml").read_text(encoding="utf-8"), encoding="utf-8"
    )
    (tmp_path / "scara_604s.urdf").write_text(
        scara.urdf_path.read_text(encoding="utf-8").replace(
            '<joint name="joint3_quill" type="prismatic">',
            '<joint name="joint3_quill" type="fixed">',
        ),
        encoding="utf-8",
    )
    monkeypatch.setattr(robots, "ROBOTS_DIR", tmp_path)
    with pytest.raises(ConfigError, match="joint 'joint3_quill' is not a revolute, continuous"):
        robot_description("scara_604s")


def test_a_transmission_naming_a_joint_does_not_hide_its_type(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scara = robot_description("scara_604s")
    transmission = (
        '<transmission name="t3"><type>transmission_interface/SimpleTransmission</type>'
        '<joint name="joint3_quill"><hardwareInterface>x</hardwareInterface></joint>'
        "</transmission></robot>"
    )
    (tmp_path / "scara_604s.toml").write_text(
        (robots.ROBOTS_DIR / "scara_604s.toml").read_text(encoding="utf-8"), encoding="utf-8"
    )
    (tmp_path / "scara_604s.urdf").write_text(
        scara.urdf_path.read_text(encoding="utf-8").replace("</robot>", transmission),
        encoding="utf-8",
    )
    monkeypatch.setattr(robots, "ROBOTS_DIR", tmp_path)
    assert robot_description("scara_604s").joint_units == ("rad", "rad", "m", "rad")
