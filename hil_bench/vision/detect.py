"""Find the hand marker and the target in a rendered frame by colour.

Each feature is the largest connected blob of its colour (within a tolerance per
channel). Its position is the centroid of the blob's filled outer contour, so a hole
cut by the hand marker lying on top of the target does not move the target's centre;
and the pixels of an *occluder* (the hand marker, for the target) that lie inside the
blob's convex hull count as the blob's, so an edge notch cut by the hand does not move
it either (both markers are convex; a corner covered by the hand still biases it a
little). The result is in centred image px (x right, y up) with sub-pixel precision.

"Not found" is :class:`hil_bench.errors.FeatureNotFoundError`, raised when no blob of
at least ``min_area_px`` is present, or when the blob touches the image border (it is
then cut by the frame and its centroid would be wrong).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hil_bench.errors import FeatureNotFoundError
from hil_bench.types import FloatArray

Frame = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class ColourFeature:
    """A feature's RGB colour (0-255), per-channel tolerance and minimum area in px."""

    name: str
    rgb: tuple[int, int, int]
    tolerance: int = 40
    min_area_px: float = 4.0


HAND_MARKER = ColourFeature("hand", (255, 0, 0))
TARGET = ColourFeature("target", (0, 200, 0))


def _mask(frame: Frame, feature: ColourFeature) -> Frame:
    import cv2  # (on first use: an analytic run never loads OpenCV)

    lo = np.array([max(0, c - feature.tolerance) for c in feature.rgb], dtype=np.uint8)
    hi = np.array([min(255, c + feature.tolerance) for c in feature.rgb], dtype=np.uint8)
    return np.asarray(cv2.inRange(frame, lo, hi), dtype=np.uint8)


def detect_feature_px(
    frame: Frame, feature: ColourFeature, occluder: ColourFeature | None = None
) -> FloatArray:
    """Centred px (2,) of ``feature`` in an (H, W, 3) RGB frame; raises FeatureNotFoundError.

    ``occluder``: a feature that may lie on top of this one (see the module docstring).
    """
    import cv2

    height, width = frame.shape[:2]
    mask = _mask(frame, feature)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise FeatureNotFoundError(f"{feature.name} not found in the frame")
    best = max(contours, key=lambda c: (cv2.contourArea(c), len(c)))
    x, y, w, h = cv2.boundingRect(best)
    if x == 0 or y == 0 or x + w >= width or y + h >= height:
        raise FeatureNotFoundError(f"{feature.name} touches the image border")
    filled = np.zeros((h, w), dtype=np.uint8)
    cv2.drawContours(filled, [best], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
    if occluder is not None:
        hull = np.zeros((h, w), dtype=np.uint8)
        cv2.drawContours(
            hull, [cv2.convexHull(best)], -1, 255, thickness=cv2.FILLED, offset=(-x, -y)
        )
        covered = _mask(frame[y : y + h, x : x + w], occluder)
        filled |= hull & covered
    moments = cv2.moments(filled, binaryImage=True)
    if moments["m00"] < feature.min_area_px:
        raise FeatureNotFoundError(
            f"{feature.name} not found (blob under {feature.min_area_px} px)"
        )
    col = x + moments["m10"] / moments["m00"]
    row = y + moments["m01"] / moments["m00"]
    return np.array([col + 0.5 - width / 2.0, height / 2.0 - row - 0.5])


@dataclass(frozen=True)
class Detection:
    """Detected hand and target, centred px (2,) each."""

    hand_px: FloatArray
    target_px: FloatArray


def detect_hand_and_target(
    frame: Frame, hand: ColourFeature = HAND_MARKER, target: ColourFeature = TARGET
) -> Detection:
    """Both features of one frame; raises FeatureNotFoundError naming the missing one."""
    return Detection(
        hand_px=detect_feature_px(frame, hand),
        target_px=detect_feature_px(frame, target, occluder=hand),
    )
