"""Where a PyBullet client's visible shapes are: the corners of a box around each, in the world.

A rendered frame is background except where a visual shape lands, and TinyRenderer's
cost grows with the pixels it is asked for (about 35 ns a pixel here, a whole
582 x 512 frame 10-14 ms). :func:`visual_corners_mm` gives, for every visual shape
that is drawn, the 8 corners of a box that contains it, in world mm: the box itself,
the cube around a sphere, the box around a cylinder or capsule. A convex shape in
front of the camera projects inside the convex hull of its box's projected corners,
so :class:`~hil_bench.vision.render.Renderer` renders only the image windows that
hold those (``docs/camera.md``, "How a frame is rendered").

A shape this module cannot bound (a mesh, a plane, anything else) makes it return
None: the renderer then draws the whole frame. A shape with alpha 0 is not drawn
(``hide_robot``) and is left out. Bodies loaded from URDF or made with
``createMultiBody`` are bounded; an MJCF ``fromto`` capsule, built around its two
points rather than its visual frame, is not (the bench loads none).
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from hil_bench.types import FloatArray

__all__ = ["visual_corners_mm"]

_HULL_MARGIN_M = 0.001  # Bullet draws a cylinder or capsule as a convex hull with this margin
_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def _half_extents_m(geometry: int, dimensions: tuple[float, ...]) -> FloatArray | None:
    """Half sides (3,) m of a box around a shape in its visual frame; None if unbounded here."""
    if geometry == p.GEOM_BOX:  # dimensions: the full sides
        return np.asarray(dimensions[:3], dtype=float) / 2.0
    if geometry == p.GEOM_SPHERE:  # dimensions[0]: the radius
        return np.full(3, float(dimensions[0]))
    if geometry in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):  # length and radius
        length, radius = float(dimensions[0]), float(dimensions[1])
        # a cube around it, whichever its axis, and TinyRenderer's 1 mm hull margin
        return np.full(3, length / 2.0 + radius + _HULL_MARGIN_M)
    return None


def _rotations(quaternions: FloatArray) -> FloatArray:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4) in PyBullet's (x, y, z, w) order."""
    x, y, z, w = quaternions.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


Pose = tuple[tuple[float, ...], ...]
"""(position (3,) m, quaternion (4,) x y z w)."""


def _link_frames(client_id: int, body: int, links: list[int]) -> list[Pose]:
    """World pose (position m, quaternion) of each link's own (URDF) frame; -1 is the base."""
    frames: list[Pose] = []
    children = [link for link in links if link >= 0]
    states = (
        p.getLinkStates(body, children, computeForwardKinematics=True, physicsClientId=client_id)
        if children
        else []
    )
    by_link = {link: (s[4], s[5]) for link, s in zip(children, states, strict=True)}
    for link in links:
        if link >= 0:
            frames.append(by_link[link])
            continue
        # the base's reported pose is its inertial frame's; its visuals sit in its own frame
        com, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client_id)
        local_com, local_orientation = p.getDynamicsInfo(body, -1, physicsClientId=client_id)[3:5]
        inverse = p.invertTransform(local_com, local_orientation)
        frames.append(p.multiplyTransforms(com, orientation, *inverse))
    return frames


_LOCAL_BOXES: dict[tuple[object, ...], FloatArray | None] = {}


def _local_box_m(
    geometry: int,
    dimensions: tuple[float, ...],
    position: tuple[float, ...],
    orientation: tuple[float, ...],
) -> FloatArray | None:
    """Corners (8, 3) m of a box around a visual shape, in its link's frame (memoised)."""
    key = (geometry, dimensions, position, orientation)
    if key not in _LOCAL_BOXES:
        half = _half_extents_m(geometry, dimensions)
        if half is None:
            box = None
        else:
            rotation = _rotations(np.asarray([orientation], dtype=float))[0]
            box = (_SIGNS * half) @ rotation.T + np.asarray(position, dtype=float)
        _LOCAL_BOXES[key] = box
    return _LOCAL_BOXES[key]


def visual_corners_mm(client_id: int) -> FloatArray | None:
    """Corners (N, 8, 3) mm, in the world, of a box around each drawn visual shape of the
    client's bodies as they stand now; None where a shape cannot be bounded (mesh, plane)."""
    boxes: list[FloatArray] = []  # (8, 3) m, in the link's frame
    owners: list[tuple[int, int]] = []  # (body, link) of each box
    for index in range(p.getNumBodies(physicsClientId=client_id)):
        body = p.getBodyUniqueId(index, physicsClientId=client_id)
        for shape in p.getVisualShapeData(body, physicsClientId=client_id):
            link, geometry, dimensions, position, orientation, rgba = (
                shape[1], shape[2], shape[3], shape[5], shape[6], shape[7]
            )  # fmt: skip
            if rgba[3] == 0.0:  # not drawn (TinyRenderer skips exactly alpha 0; hiding is
                continue  # per link: changeVisualShape recolours every shape of the link)
            box = _local_box_m(geometry, dimensions, position, orientation)
            if box is None:
                return None
            boxes.append(box)
            owners.append((body, link))
    if not boxes:
        return np.empty((0, 8, 3))
    poses: dict[tuple[int, int], Pose] = {}
    for body in dict.fromkeys(b for b, _ in owners):
        links = list(dict.fromkeys(link for b, link in owners if b == body))
        poses.update(
            zip(((body, link) for link in links), _link_frames(client_id, body, links), strict=True)
        )
    positions = np.asarray([poses[o][0] for o in owners], dtype=float)  # (N, 3)
    rotations = _rotations(np.asarray([poses[o][1] for o in owners], dtype=float))  # (N, 3, 3)
    local = np.stack(boxes)  # (N, 8, 3)
    world_m = np.einsum("nij,nkj->nki", rotations, local) + positions[:, None, :]
    corners_mm: FloatArray = world_m * 1000.0
    return corners_mm
