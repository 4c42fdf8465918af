"""VideoCaptureSource on a small generated video file; the detector finds the drawn marker."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from drivers.camera import CameraSource, VideoCaptureSource
from drivers.camera.feed import CameraOption, parse_camera_option
from hil_bench.errors import ConfigError
from hil_bench.runner.markers import marker_features
from hil_bench.scenarios import load_scenario
from hil_bench.vision.detect import HAND_MARKER, TARGET, detect_feature_px

WIDTH_PX, HEIGHT_PX, FRAMES = 160, 120, 5


def _write_video(path: Path, bgr_marker: tuple[int, int, int]) -> list[tuple[int, int]]:
    """A grey video whose marker moves right 10 px a frame; its centres (col, row) px."""
    writer = cv2.VideoWriter(
        str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, (WIDTH_PX, HEIGHT_PX)
    )
    assert writer.isOpened()
    centres = []
    for k in range(FRAMES):
        image = np.full((HEIGHT_PX, WIDTH_PX, 3), 90, np.uint8)
        centre = (50 + 10 * k, 60)
        cv2.circle(image, centre, 8, bgr_marker, thickness=-1)
        writer.write(image)
        centres.append(centre)
    writer.release()
    return centres


def test_frames_of_a_video_file_come_out_rgb_and_the_marker_is_found(tmp_path: Path) -> None:
    path = tmp_path / "hand.avi"
    centres = _write_video(path, (0, 0, 255))  # red, in OpenCV's BGR
    source = VideoCaptureSource(str(path))
    assert isinstance(source, CameraSource)
    for k, (col, row) in enumerate(centres):
        got = source.read()
        assert got is not None
        seq, _capture_s, frame = got
        assert seq == k
        assert frame.shape == (HEIGHT_PX, WIDTH_PX, 3)
        assert frame[row, col, 0] > 200
        assert frame[row, col, 2] < 60
        u, v = detect_feature_px(frame, HAND_MARKER)
        assert u == pytest.approx(col + 0.5 - WIDTH_PX / 2, abs=1.0)
        assert v == pytest.approx(HEIGHT_PX / 2 - row - 0.5, abs=1.0)
    assert source.read() is None
    assert source.exhausted
    source.close()
    source.close()


def test_marker_thresholds_come_from_the_scenario_camera_table(tmp_path: Path) -> None:
    default, _ = load_scenario("paper-static", [])
    assert marker_features(default) == (HAND_MARKER, TARGET)
    scenario, _ = load_scenario(
        "paper-static", ["camera.hand.rgb=[255,200,0]", "camera.hand.tolerance=50"]
    )
    hand, target = marker_features(scenario)
    assert (hand.rgb, hand.tolerance, target) == ((255, 200, 0), 50, TARGET)
    path = tmp_path / "yellow.avi"
    centres = _write_video(path, (0, 200, 255))  # yellow-orange in BGR
    source = VideoCaptureSource(str(path))
    got = source.read()
    assert got is not None
    u, _ = detect_feature_px(got[2], hand)
    assert u == pytest.approx(centres[0][0] + 0.5 - WIDTH_PX / 2, abs=1.0)
    source.close()


def test_a_camera_that_cannot_be_opened_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot open the camera"):
        VideoCaptureSource(str(tmp_path / "missing.avi"))


@pytest.mark.parametrize(
    ("text", "option"),
    [
        ("stream", CameraOption("stream")),
        ("stream:5001", CameraOption("stream", port=5001)),
        ("video:0", CameraOption("video", target=0)),
        ("video:/tmp/a.mp4", CameraOption("video", target="/tmp/a.mp4")),
    ],
)
def test_the_camera_option_parses(text: str, option: CameraOption) -> None:
    assert parse_camera_option(text) == option


@pytest.mark.parametrize("text", ["", "stream:0", "stream:x", "video", "video:", "usb:0"])
def test_a_bad_camera_option_is_a_config_error(text: str) -> None:
    with pytest.raises(ConfigError, match="camera="):
        parse_camera_option(text)
