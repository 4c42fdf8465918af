"""The recording's blueprint: the viewer laid out like the paper's figures.

Left, the camera's image with the detected (large) and true (small) hand and target,
and below it the image-space trajectory so far (the same points over every sample
up to the time cursor). Middle, the panels of the paper's Figs. 2 and 3 for x and y
side by side: (a) input p*, output p and the true p; (b) the control u and the
commanded hand velocity; (c) the TD's x1 tracking p*; (d) the ESO's z1 tracking p
and its z2 against the true total disturbance. Right, in tabs: the 3D scene (robot,
hand, target, camera frustum), the error, the loop's timing, and the run's events.

The plant server's recording (:func:`plant_blueprint`): the camera's image points and
the 3D scene on the left; the commands received against the velocity applied per
axis, the seqs, the status bits and the events on the right.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from hil_bench.runner.recording import (
    IMAGE_ENTITY,
    IMAGE_POINT_NAMES,
    RecordingScene,
    column_entity,
)

__all__ = ["blueprint", "plant_blueprint"]

_POINTS = [f"{IMAGE_ENTITY}/{name}" for name in IMAGE_POINT_NAMES]


def _camera(name: str) -> rrb.Spatial2DView:
    """The camera panel: the frame and the image points over it."""
    return rrb.Spatial2DView(
        name=name, origin=IMAGE_ENTITY, contents=[f"/{IMAGE_ENTITY}", *(f"/{p}" for p in _POINTS)]
    )


def _series(name: str, *columns: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(
        name=name, origin="/", contents=[f"/{column_entity(c)}" for c in columns]
    )


def _axis_panels(axis: str) -> list[rrb.TimeSeriesView]:
    v = "vx" if axis == "x" else "vy"
    return [
        _series(
            f"(a) {axis}: input p*, output p",
            f"ref_{axis}_px",
            f"hand_{axis}_px",
            f"true_hand_{axis}_px",
        ),
        _series(f"(b) {axis}: control u, command", f"u_{axis}_mm_s", f"cmd_{v}_mm_s"),
        _series(f"(c) {axis}: TD x1 tracks p*", f"ref_{axis}_px", f"td_x1_{axis}_px"),
        _series(f"(d) {axis}: ESO z1 tracks p", f"hand_{axis}_px", f"eso_z1_{axis}_px"),
        _series(f"(d) {axis}: ESO z2, true a", f"eso_z2_{axis}_px_s", f"dist_true_{axis}_px_s"),
    ]


def _plant_series(name: str, *entities: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(name=name, origin="/", contents=[f"/plant/{e}" for e in entities])


def _spatial(robot_entity: str | None) -> rrb.Spatial3DView:
    return rrb.Spatial3DView(
        name="3D: robot, hand, target, camera",
        origin="/world",
        contents=[
            "+ /world/**",
            *([f"- /{robot_entity}/collision_geometries/**"] if robot_entity else []),
        ],
    )


def plant_blueprint(scene: RecordingScene, robot_entity: str | None = None) -> rrb.Blueprint:
    """The layout of a plant server's recording (``hil-bench plant --record``)."""
    camera = _camera("camera: measured (large) and true (small) hand and target")
    velocity = [
        _plant_series(
            f"{axis}: command received, velocity applied (mm/s)",
            f"command/v{axis}_mm_s",
            f"state/applied_v{axis}_mm_s",
        )
        for axis in "xyz"
    ]
    side = rrb.Vertical(
        *velocity,
        _plant_series("seqs: command, applied, report", "command/seq", "state/applied_seq"),
        rrb.Tabs(
            rrb.TextLogView(name="events", origin="/events"),
            _plant_series("status bits, refused", "state/status", "state/refused"),
            _plant_series("features' age (s)", "state/capture_age_s"),
            _plant_series("hand (mm)", "state/hand_x_mm", "state/hand_y_mm", "state/hand_z_mm"),
        ),
        name=f"plant: {scene.name}",
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(camera, _spatial(robot_entity)), side),
        rrb.TimePanel(timeline="plant_time", play_state="following", state="collapsed"),
        collapse_panels=True,
    )


def blueprint(scene: RecordingScene, robot_entity: str | None = None) -> rrb.Blueprint:
    """The layout of a recording of ``scene``'s run; ``robot_entity``: where the URDF is
    (its collision shapes are hidden: the visual ones are what the camera renders)."""
    camera = _camera("camera: detected (large) and true (small) hand and target")
    trajectory = rrb.Spatial2DView(
        name="image trajectory so far",
        origin=IMAGE_ENTITY,
        contents=[f"/{p}" for p in _POINTS],
        time_ranges=[
            rrb.VisibleTimeRange(
                timeline,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            )
            for timeline in ("sample", "plant_time")
        ],
    )
    x_panels, y_panels = _axis_panels("x"), _axis_panels("y")
    figures = rrb.Vertical(
        *(rrb.Horizontal(x, y) for x, y in zip(x_panels, y_panels, strict=True)),
        name=f"Figs. 2-3: {scene.name}",
    )
    timing = _series(
        "timing: period, stages, latency (s)",
        "period_s",
        "t_acquire_s",
        "t_detect_s",
        "t_control_s",
        "t_send_s",
        "latency_s",
        "e2e_latency_s",
    )
    side = rrb.Tabs(
        _spatial(robot_entity),
        _series("error (px)", "error_px", "true_error_px"),
        timing,
        rrb.TextLogView(name="events", origin="/events"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(camera, trajectory),
            figures,
            side,
            column_shares=[2.0, 3.0, 2.0],
        ),
        rrb.TimePanel(timeline="sample", play_state="following", state="collapsed"),  # at the end
        collapse_panels=True,
    )
