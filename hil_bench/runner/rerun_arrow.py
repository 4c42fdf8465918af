"""A batch of ticks as Arrow record batches in rerun's column layout, and URDF joint motion.

rerun's ``send_columns`` costs about 2 us per row per entity on this machine (a
batch of points or transforms), ``send_record_batch`` of many entities' columns at
once a small part of that; so :class:`ComponentBatches` gathers every entity's
component columns of a batch of ticks, groups those that hold a value at the same
rows, and makes one record batch per group (the two timelines and the columns,
each named and tagged as rerun's own archetypes tag them). Imports pyarrow (which
rerun-sdk brings), not rerun.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pyarrow as pa

from hil_bench.types import FloatArray

__all__ = ["TIMELINES", "ComponentBatches", "joint_motion", "positions", "strings"]

TIMELINES = ("sample", "plant_time")
"""The index columns of every batch: the log's sample (int64) and plant time (duration ns)."""

BoolArray = npt.NDArray[np.bool_]


def positions(points: FloatArray) -> pa.Array:
    """Points (n, k) as rerun's fixed-size lists of k float32."""
    points = np.ascontiguousarray(points, dtype=np.float32)
    item = pa.field("item", pa.float32(), nullable=False)
    return pa.FixedSizeListArray.from_arrays(
        pa.array(points.ravel()), type=pa.list_(item, points.shape[1])
    )


def strings(text: str, n: int) -> pa.Array:
    """``text`` n times, as Arrow strings."""
    return pa.array([text] * n, pa.string())


class ComponentBatches:
    """Component columns of a batch of ticks, to be sent as a few Arrow record batches.

    Args:
        sample: the ticks' sample numbers, (n,).
        plant_time_s: the ticks' plant times, s, (n,).
    """

    def __init__(self, sample: npt.NDArray[np.int64], plant_time_s: FloatArray) -> None:
        self._sample = sample
        self._time_ns = np.round(plant_time_s * 1e9).astype(np.int64)
        self._groups: dict[bytes, tuple[BoolArray, list[tuple[pa.Field, pa.Array]]]] = {}

    def add(
        self,
        rows: BoolArray,
        entity: str,
        archetype: str,
        component: str,
        component_type: str,
        values: pa.Array,
    ) -> None:
        """A component column of ``entity`` at ``rows`` (a mask (n,); ``values`` has one
        entry per true row), e.g. ``("Points2D", "positions", "Position2D")``."""
        key = np.packbits(rows).tobytes() + rows.size.to_bytes(8, "little")
        path = entity if entity.startswith("/") else f"/{entity}"
        field = pa.field(
            f"{path}:{archetype}:{component}",
            values.type,
            metadata={
                b"rerun:kind": b"data",
                b"rerun:entity_path": path.encode(),
                b"rerun:archetype": f"rerun.archetypes.{archetype}".encode(),
                b"rerun:component": f"{archetype}:{component}".encode(),
                b"rerun:component_type": f"rerun.components.{component_type}".encode(),
            },
        )
        self._groups.setdefault(key, (rows, []))[1].append((field, values))

    def scalars(self, rows: BoolArray, entity: str, values: FloatArray) -> None:
        """A series: ``values`` (one per true row) as rerun's Scalars."""
        self.add(rows, entity, "Scalars", "scalars", "Scalar", pa.array(values))

    def points(self, rows: BoolArray, entity: str, points: FloatArray) -> None:
        """Points (one (2,) or (3,) per true row) as rerun's Points2D or Points3D."""
        k = points.shape[1]
        self.add(rows, entity, f"Points{k}D", "positions", f"Position{k}D", positions(points))

    def record_batches(self) -> list[pa.RecordBatch]:
        """One record batch per set of rows: the two timelines, then its columns."""
        batches = []
        for rows, columns in self._groups.values():
            fields = [pa.field(TIMELINES[0], pa.int64()), pa.field(TIMELINES[1], pa.duration("ns"))]
            arrays = [
                pa.array(self._sample[rows], pa.int64()),
                pa.array(self._time_ns[rows], pa.duration("ns")),
            ]
            fields += [f for f, _ in columns]
            arrays += [a for _, a in columns]
            batches.append(pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields)))
        return batches


def _quaternion_rpy(rpy: Sequence[float]) -> FloatArray:
    """The rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` (URDF's fixed-axis rpy) as xyzw (4,)."""
    r, p, y = (v / 2.0 for v in rpy)
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def _multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Quaternion products ``a b`` of xyzw rows (n, 4) or (4,)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Vectors ``v`` (n, 3) turned by the unit quaternion ``q`` xyzw (4,)."""
    u, w = q[:3], q[3]
    t = 2.0 * np.cross(u, v)
    return np.asarray(v + w * t + np.cross(u, t), dtype=np.float64)


def joint_motion(joint: Any, values: FloatArray | Sequence[float]) -> tuple[FloatArray, FloatArray]:
    """A URDF joint's transforms child -> parent at ``values`` (n,) (rad, or m for a prismatic
    joint): translations (n, 3) m and rotations xyzw (n, 4), as rerun's
    ``UrdfJoint.compute_transform`` gives them one at a time (unclamped).

    ``joint`` is a ``rerun.urdf.UrdfJoint`` (its type, axis and origin are read)."""
    q = np.asarray(values, dtype=np.float64)
    n = len(q)
    axis = np.asarray(joint.axis, dtype=np.float64)
    axis = axis / (np.linalg.norm(axis) or 1.0)
    origin = np.asarray(joint.origin_xyz, dtype=np.float64)
    turn = _quaternion_rpy(joint.origin_rpy)
    translation = np.tile(origin, (n, 1))
    rotation = np.tile(turn, (n, 1))
    if joint.joint_type in ("revolute", "continuous"):
        half = q[:, None] / 2.0
        motion = np.concatenate([axis * np.sin(half), np.cos(half)], axis=1)
        rotation = _multiply(turn, motion)
    elif joint.joint_type == "prismatic":
        translation = origin + _rotate(turn, axis[None, :] * q[:, None])
    return translation, rotation
