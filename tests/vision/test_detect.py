"""Colour detection on synthetic frames: sub-pixel centres and "not found"."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose

from hil_bench.errors import FeatureNotFoundError
from hil_bench.vision.detect import HAND_MARKER, TARGET, detect_feature_px, detect_hand_and_target

W, H = 582, 512


def blank() -> np.ndarray:
    return np.full((H, W, 3), 255, dtype=np.uint8)


def disc(
    frame: np.ndarray, centre_px: tuple[float, float], radius: int, rgb: tuple[int, ...]
) -> None:
    """Draw a disc at centred px (x right, y up), with 1/16 px sub-pixel precision."""
    col = centre_px[0] + W / 2 - 0.5
    row = H / 2 - 0.5 - centre_px[1]
    centre = (round(col * 16), round(row * 16))
    cv2.circle(frame, centre, radius * 16, rgb, thickness=-1, shift=4)


def test_detects_disc_centre_with_subpixel_precision() -> None:
    frame = blank()
    disc(frame, (40.25, -17.75), 8, HAND_MARKER.rgb)
    assert_allclose(detect_feature_px(frame, HAND_MARKER), [40.25, -17.75], atol=0.1)


def test_target_centre_ignores_hole_cut_by_hand_marker() -> None:
    frame = blank()
    disc(frame, (100.0, 50.0), 20, TARGET.rgb)
    disc(frame, (104.0, 47.0), 8, HAND_MARKER.rgb)
    found = detect_hand_and_target(frame)
    assert_allclose(found.target_px, [100.0, 50.0], atol=0.1)
    assert_allclose(found.hand_px, [104.0, 47.0], atol=0.25)  # cv2 rasterisation


def test_missing_feature_raises_not_found() -> None:
    frame = blank()
    disc(frame, (0.0, 0.0), 8, HAND_MARKER.rgb)
    with pytest.raises(FeatureNotFoundError, match="target"):
        detect_hand_and_target(frame)


def test_feature_cut_by_image_border_is_not_found() -> None:
    frame = blank()
    disc(frame, (W / 2 - 3.0, 0.0), 8, TARGET.rgb)
    with pytest.raises(FeatureNotFoundError, match="border"):
        detect_feature_px(frame, TARGET)


def test_target_centre_ignores_an_edge_notch_cut_by_the_hand_marker() -> None:
    frame = blank()
    disc(frame, (100.0, 50.0), 20, TARGET.rgb)
    disc(frame, (117.0, 50.0), 8, HAND_MARKER.rgb)  # over the target's right edge
    found = detect_hand_and_target(frame)
    assert_allclose(found.target_px, [100.0, 50.0], atol=0.3)
