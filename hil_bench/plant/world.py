"""The PyBullet world of one plant: its own DIRECT client, the robot, marker and target.

Every call passes ``physicsClientId``; nothing is global, so plants can coexist.
Positions in this module's public methods are mm in the work frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p

from hil_bench.errors import ConfigError
from hil_bench.plant.display import require_display
from hil_bench.types import FloatArray
from robots import RobotDescription

HAND_RGBA = (1.0, 0.0, 0.0, 1.0)  # (255, 0, 0): hil_bench.vision.detect.HAND_MARKER
TARGET_RGBA = (0.0, 200.0 / 255.0, 0.0, 1.0)  # (0, 200, 0): detect.TARGET
MARKER_RADIUS_MM = 15.0
TARGET_HALF_SIDE_MM = 20.0
# a printed marker: a 2 mm tile showed its side face off-axis (a 0.49 px detection bias)
TARGET_HALF_THICKNESS_MM = 0.1


@dataclass(frozen=True)
class JointInfo:
    """The driven joints: PyBullet indices, limits (rad or m) and rate/force limits."""

    indices: tuple[int, ...]
    lower: FloatArray
    upper: FloatArray
    max_rate: FloatArray
    max_force: FloatArray
    translation_mask: FloatArray
    dof_columns: tuple[int, ...]
    n_dof: int


class RobotWorld:
    """Owns a physics client (DIRECT, or GUI on request) with one robot, marker and target.

    ``gui=True`` opens PyBullet's GUI window instead (one per process, and only where
    a display exists: ``ConfigError`` otherwise); frames are still rendered with the
    TinyRenderer, so what the controller sees does not change.
    """

    def __init__(
        self, desc: RobotDescription, physics_step_s: float, gravity: bool, gui: bool = False
    ) -> None:
        self.desc = desc
        if gui:
            require_display()
        self.client_id: int = p.connect(p.GUI if gui else p.DIRECT)
        if self.client_id < 0:
            raise ConfigError("PyBullet could not open its GUI (only one GUI per process)")
        cid = self.client_id
        p.setTimeStep(physics_step_s, physicsClientId=cid)
        p.setGravity(0.0, 0.0, -9.81 if gravity else 0.0, physicsClientId=cid)
        base_m = [v / 1000.0 for v in desc.base_position_mm]
        self.robot_id: int = p.loadURDF(
            str(desc.urdf_path), basePosition=base_m, useFixedBase=True, physicsClientId=cid
        )
        self.joints = self._read_joints()
        self.marker_link = self._link_index(desc.marker_link)
        self.marker_offset_m = np.asarray(desc.marker_offset_mm, dtype=np.float64) / 1000.0
        self._marker_offset = (
            tuple(float(v) for v in self.marker_offset_m) if self.marker_offset_m.any() else None
        )
        self._masked_columns = [  # (dof column, 1.0 for translation joints else 0.0)
            (c, float(m))
            for c, m in zip(self.joints.dof_columns, self.joints.translation_mask, strict=True)
        ]
        self._zero_dofs = [0.0] * self.joints.n_dof
        self._q_cache: tuple[float, ...] | None = None
        self._joint_index_list = list(self.joints.indices)
        self._zero_rates = [[0.0] for _ in self.joints.indices]
        self._hand_cache: tuple[float, float, float] | None = None
        self._hand_local_m = self._hand_in_com_frame_m()
        self.marker_body: int | None = None
        if not desc.marker_in_urdf:
            self.marker_body = self._visual_body(
                p.createVisualShape(
                    p.GEOM_SPHERE,
                    radius=MARKER_RADIUS_MM / 1000.0,
                    rgbaColor=HAND_RGBA,
                    physicsClientId=cid,
                )
            )
        half = [TARGET_HALF_SIDE_MM / 1000.0] * 2 + [TARGET_HALF_THICKNESS_MM / 1000.0]
        self.target_body = self._visual_body(
            p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=TARGET_RGBA, physicsClientId=cid
            )
        )

    def _visual_body(self, visual_shape: int) -> int:
        body: int = p.createMultiBody(
            baseMass=0.0, baseVisualShapeIndex=visual_shape, physicsClientId=self.client_id
        )
        return body

    def _link_index(self, name: str) -> int:
        cid = self.client_id
        for j in range(p.getNumJoints(self.robot_id, physicsClientId=cid)):
            if p.getJointInfo(self.robot_id, j, physicsClientId=cid)[12].decode() == name:
                return j
        raise ConfigError(f"robot {self.desc.name}: no link named {name!r}")

    def _read_joints(self) -> JointInfo:
        cid = self.client_id
        by_name: dict[str, tuple[int, int, float, float, float, float]] = {}
        dof = 0
        for j in range(p.getNumJoints(self.robot_id, physicsClientId=cid)):
            info = p.getJointInfo(self.robot_id, j, physicsClientId=cid)
            if info[2] == p.JOINT_FIXED:
                continue
            by_name[info[1].decode()] = (j, dof, info[8], info[9], info[11], info[10])
            dof += 1
        missing = [n for n in self.desc.joints if n not in by_name]
        if missing:
            raise ConfigError(f"robot {self.desc.name}: joints not in URDF: {missing}")
        rows = [by_name[n] for n in self.desc.joints]
        # a joint without limits reads lower > upper in PyBullet (0 and -1): unbounded
        unlimited = [r[2] > r[3] for r in rows]
        return JointInfo(
            indices=tuple(r[0] for r in rows),
            lower=np.array([-np.inf if u else r[2] for r, u in zip(rows, unlimited, strict=True)]),
            upper=np.array([np.inf if u else r[3] for r, u in zip(rows, unlimited, strict=True)]),
            max_rate=np.array([r[4] if r[4] > 0 else 1.0 for r in rows]),
            max_force=np.array([r[5] if r[5] > 0 else 100.0 for r in rows]),
            translation_mask=np.array(
                [1.0 if n in self.desc.translation_joints else 0.0 for n in self.desc.joints]
            ),
            dof_columns=tuple(r[1] for r in rows),
            n_dof=dof,
        )

    def joint_position_tuple(self) -> tuple[float, ...]:
        """Driven joint positions (n,) in rad or m, as plain floats (cached until they change)."""
        if self._q_cache is None:
            states = p.getJointStates(
                self.robot_id, self.joints.indices, physicsClientId=self.client_id
            )
            self._q_cache = tuple(float(s[0]) for s in states)
        return self._q_cache

    def set_joint_positions(self, q: Sequence[float] | FloatArray) -> None:
        """Teleport the driven joints to ``q`` (n,) with zero velocity."""
        values = [float(v) for v in q]
        if len(values) != len(self.joints.indices):
            raise ValueError(f"{len(values)} joint positions for {len(self.joints.indices)} joints")
        p.resetJointStatesMultiDof(
            self.robot_id,
            self._joint_index_list,
            [[v] for v in values],
            targetVelocities=self._zero_rates,
            physicsClientId=self.client_id,
        )
        self._q_cache = tuple(values)
        self._hand_cache = None

    def hand_point_m(self) -> tuple[float, float, float]:
        """The hand point W in metres (marker link origin plus the marker offset), cached
        until the joints move."""
        if self._hand_cache is None:
            state = p.getLinkState(
                self.robot_id,
                self.marker_link,
                computeForwardKinematics=True,
                physicsClientId=self.client_id,
            )
            x, y, z = state[4]
            if self._marker_offset:
                ox, oy, oz = self._marker_offset
                m = p.getMatrixFromQuaternion(state[5])
                x += m[0] * ox + m[1] * oy + m[2] * oz
                y += m[3] * ox + m[4] * oy + m[5] * oz
                z += m[6] * ox + m[7] * oy + m[8] * oz
            self._hand_cache = (float(x), float(y), float(z))
        return self._hand_cache

    def _hand_in_com_frame_m(self) -> list[float]:
        """The hand point in the marker link's centre-of-mass frame (constant: both are
        fixed to the link), the local position ``calculateJacobian`` needs."""
        state = p.getLinkState(
            self.robot_id,
            self.marker_link,
            computeForwardKinematics=True,
            physicsClientId=self.client_id,
        )
        com = np.asarray(state[0], dtype=np.float64)
        com_rot = np.asarray(p.getMatrixFromQuaternion(state[1]), dtype=np.float64).reshape(3, 3)
        return [float(v) for v in com_rot.T @ (np.array(self.hand_point_m()) - com)]

    def hand_jacobian_rows(self, q: FloatArray | Sequence[float]) -> list[list[float]]:
        """Linear Jacobian of the hand point w.r.t. the driven joints, 3 rows of n plain
        floats (m/rad, m/m); columns of joints that are not translation joints are zero."""
        all_q = self._zero_dofs.copy()
        for column, value in zip(self.joints.dof_columns, q, strict=True):
            all_q[column] = float(value)
        linear, _ = p.calculateJacobian(
            self.robot_id,
            self.marker_link,
            self._hand_local_m,
            all_q,
            self._zero_dofs,
            self._zero_dofs,
            physicsClientId=self.client_id,
        )
        columns = self._masked_columns
        return [[row[c] * m for c, m in columns] for row in linear]

    def command_joint_rates(self, qdot: FloatArray | Sequence[float]) -> None:
        """Velocity-control the driven joints at ``qdot`` (n,) for the next steps."""
        p.setJointMotorControlArray(
            self.robot_id,
            list(self.joints.indices),
            p.VELOCITY_CONTROL,
            targetVelocities=[float(v) for v in qdot],
            forces=self.joints.max_force.tolist(),
            physicsClientId=self.client_id,
        )

    def step(self) -> None:
        """One physics step."""
        p.stepSimulation(physicsClientId=self.client_id)
        self._q_cache = None
        self._hand_cache = None

    def place_target_mm(self, point_mm: FloatArray) -> None:
        """Put the target tile so its top face's centre is at ``point_mm`` (3,)."""
        centre = np.asarray(point_mm, dtype=np.float64) / 1000.0
        centre[2] -= TARGET_HALF_THICKNESS_MM / 1000.0
        p.resetBasePositionAndOrientation(
            self.target_body, centre.tolist(), [0, 0, 0, 1], physicsClientId=self.client_id
        )

    def sync_marker(self) -> None:
        """Move a plant-drawn marker (robots without one in the URDF) onto the hand point."""
        if self.marker_body is not None:
            p.resetBasePositionAndOrientation(
                self.marker_body,
                list(self.hand_point_m()),
                [0, 0, 0, 1],
                physicsClientId=self.client_id,
            )

    def hide_robot(self) -> None:
        """Make the robot's links invisible to the renderer (the marker stays visible)."""
        cid = self.client_id
        for link in range(-1, p.getNumJoints(self.robot_id, physicsClientId=cid)):
            if link == self.marker_link and self.desc.marker_in_urdf:
                continue
            p.changeVisualShape(self.robot_id, link, rgbaColor=[0, 0, 0, 0], physicsClientId=cid)

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self.client_id >= 0:
            p.disconnect(physicsClientId=self.client_id)
            self.client_id = -1
