"""Robot models: one URDF and one TOML description per robot.

Adding a robot is adding ``robots/<name>.toml`` (and its URDF, unless the
description points into pybullet_data with ``urdf = "pybullet_data:<path>"``).
Lengths in the TOML are in mm; joint values in rad (revolute) or m (prismatic),
as PyBullet reads them.
"""

from __future__ import annotations

import dataclasses
import importlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError

ROBOTS_DIR = Path(__file__).resolve().parent
_PYBULLET_DATA_PREFIX = "pybullet_data:"


@dataclass(frozen=True)
class RobotDescription:
    """What the plant needs to know about one robot (mm for lengths)."""

    name: str
    urdf_path: Path
    description: str
    base_position_mm: tuple[float, float, float]
    joints: tuple[str, ...]
    translation_joints: tuple[str, ...]
    marker_link: str
    marker_offset_mm: tuple[float, float, float]
    marker_in_urdf: bool
    rest_positions: tuple[float, ...]
    ik_seeds: tuple[tuple[float, ...], ...]
    workspace_min_mm: tuple[float, float, float]
    workspace_max_mm: tuple[float, float, float]
    max_speed_mm_s: float
    #: joints whose 0 is a straight-arm singularity: Cartesian motion keeps each on the
    #: side of 0 it starts on, at least ``branch_margin_rad`` from it
    branch_joints: tuple[str, ...] = ()
    branch_margin_rad: float = 0.1
    #: each driven joint's unit, read from the URDF: "rad" (revolute, continuous) or
    #: "m" (prismatic), in the order of ``joints``
    joint_units: tuple[str, ...] = ()


def robot_names() -> list[str]:
    """Names of the robots shipped in this directory, sorted."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.toml"))


def _toml_loads(text: str) -> dict[str, Any]:
    try:
        module = importlib.import_module("tomllib")
    except ModuleNotFoundError:  # Python 3.10
        module = importlib.import_module("tomli")
    result: dict[str, Any] = module.loads(text)
    return result


def _resolve_urdf(value: str) -> Path:
    if value.startswith(_PYBULLET_DATA_PREFIX):
        import pybullet_data

        return Path(pybullet_data.getDataPath()) / value[len(_PYBULLET_DATA_PREFIX) :]
    return ROBOTS_DIR / value


def _vec3(data: dict[str, Any], key: str, source: Path) -> tuple[float, float, float]:
    value = data[key]
    if len(value) != 3:
        raise ConfigError(f"{source}: {key} must have 3 numbers, got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def described_robot(name: str) -> RobotDescription | None:
    """``robots/<name>.toml``'s description, or None where this bench has none that loads
    (a real cell's arm, driven over a socket or CAN: the run goes on without it)."""
    try:
        return robot_description(name)
    except ConfigError:
        return None


def robot_description(name: str) -> RobotDescription:
    """Read ``robots/<name>.toml``; raise :class:`ConfigError` if unknown or malformed."""
    source = ROBOTS_DIR / f"{name}.toml"
    if not source.is_file():
        raise ConfigError(f"unknown robot {name!r}; known: {', '.join(robot_names())}")
    data = _toml_loads(source.read_text(encoding="utf-8"))
    try:
        joints = tuple(str(j) for j in data["joints"])
        translation = tuple(str(j) for j in data.get("translation_joints", joints))
        rest = tuple(float(q) for q in data["rest_positions"])
        desc = RobotDescription(
            name=str(data["name"]),
            urdf_path=_resolve_urdf(str(data["urdf"])),
            description=str(data.get("description", "")),
            base_position_mm=_vec3(data, "base_position_mm", source),
            joints=joints,
            translation_joints=translation,
            marker_link=str(data["marker_link"]),
            marker_offset_mm=_vec3(data, "marker_offset_mm", source),
            marker_in_urdf=bool(data["marker_in_urdf"]),
            rest_positions=rest,
            ik_seeds=tuple(tuple(float(q) for q in seed) for seed in data.get("ik_seeds", [])),
            workspace_min_mm=_vec3(data, "workspace_min_mm", source),
            workspace_max_mm=_vec3(data, "workspace_max_mm", source),
            max_speed_mm_s=float(data["max_speed_mm_s"]),
            branch_joints=tuple(str(j) for j in data.get("branch_joints", [])),
            branch_margin_rad=float(data.get("branch_margin_rad", 0.1)),
        )
    except KeyError as exc:
        raise ConfigError(f"{source}: missing field {exc.args[0]!r}") from exc
    if desc.name != name:
        raise ConfigError(f"{source}: name = {desc.name!r} does not match the file name")
    if any(len(seed) != len(joints) for seed in (rest, *desc.ik_seeds)):
        raise ConfigError(f"{source}: rest_positions and ik_seeds need one value per joint")
    if not set(translation) <= set(joints):
        raise ConfigError(f"{source}: translation_joints must be a subset of joints")
    if not set(desc.branch_joints) <= set(joints):
        raise ConfigError(f"{source}: branch_joints must be a subset of joints")
    if not 0.0 <= desc.branch_margin_rad < 1.0:
        raise ConfigError(f"{source}: branch_margin_rad must be in [0, 1) rad")
    if not desc.urdf_path.is_file():
        raise ConfigError(f"{source}: URDF not found at {desc.urdf_path}")
    return dataclasses.replace(desc, joint_units=_joint_units(desc.urdf_path, joints, source))


_UNIT_OF_JOINT_TYPE = {"revolute": "rad", "continuous": "rad", "prismatic": "m"}


def _joint_units(urdf_path: Path, joints: tuple[str, ...], source: Path) -> tuple[str, ...]:
    """The unit ("rad" or "m") of each of ``joints``, from its type in the URDF."""
    try:
        root = ET.parse(urdf_path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ConfigError(f"{source}: URDF {urdf_path} unreadable: {exc}") from None
    # (the robot's own joints only: a <transmission> names joints too, without a type)
    types = {j.get("name"): j.get("type") for j in root.findall("joint")}
    units = []
    for name in joints:
        unit = _UNIT_OF_JOINT_TYPE.get(str(types.get(name)))
        if unit is None:
            raise ConfigError(
                f"{source}: joint {name!r} is not a revolute, continuous or prismatic "
                f"joint of {urdf_path.name} (type {types.get(name)!r})"
            )
        units.append(unit)
    return tuple(units)
