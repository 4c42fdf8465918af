"""The loop's detect stage: find the hand and the target in a frame.

Observations that already carry image positions (analytic mode, a smart camera)
pass through untouched, even if they also carry a frame. A frame without
positions is searched with OpenCV colour segmentation and
moments (:mod:`hil_bench.vision.detect`); a feature that is not found becomes
``None``, which the controller treats as missing data.
"""

from __future__ import annotations

import dataclasses

from drivers.types import Observation
from hil_bench.errors import FeatureNotFoundError
from hil_bench.runtime.loop import Tick
from hil_bench.vision.detect import HAND_MARKER, TARGET, ColourFeature, detect_feature_px


class FrameDetector:
    """``detect(obs, tick)``: fill ``hand_px`` and ``target_px`` from ``obs.frame``.

    Counts the frames where a feature was not found in ``misses``.
    """

    def __init__(self, hand: ColourFeature = HAND_MARKER, target: ColourFeature = TARGET) -> None:
        self.hand = hand
        self.target = target
        self.misses = 0

    def _find(
        self, obs: Observation, feature: ColourFeature, occluder: ColourFeature | None = None
    ) -> tuple[float, float] | None:
        assert obs.frame is not None
        try:
            p = detect_feature_px(obs.frame, feature, occluder)
        except FeatureNotFoundError:
            self.misses += 1
            return None
        return float(p[0]), float(p[1])

    def __call__(self, obs: Observation, tick: Tick) -> Observation:
        if obs.frame is None or (obs.hand_px is not None and obs.target_px is not None):
            return obs
        return dataclasses.replace(
            obs,
            hand_px=self._find(obs, self.hand),
            target_px=self._find(obs, self.target, occluder=self.hand),
        )
