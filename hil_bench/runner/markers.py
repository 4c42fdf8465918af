"""The marker colours a scenario's ``[camera]`` table gives the controller's detector."""

from __future__ import annotations

from hil_bench.scenarios.schema import MarkerSpec, Scenario
from hil_bench.vision.detect import ColourFeature

__all__ = ["colour_feature", "marker_features"]


def colour_feature(name: str, spec: MarkerSpec) -> ColourFeature:
    """The :class:`ColourFeature` of one ``[camera.hand]`` / ``[camera.target]`` table."""
    return ColourFeature(
        name, (spec.rgb[0], spec.rgb[1], spec.rgb[2]), spec.tolerance, spec.min_area_px
    )


def marker_features(scenario: Scenario) -> tuple[ColourFeature, ColourFeature]:
    """``(hand, target)`` colour features; the defaults equal HAND_MARKER and TARGET."""
    camera = scenario.camera
    return colour_feature("hand", camera.hand), colour_feature("target", camera.target)
