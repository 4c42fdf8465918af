"""The rerun side of a recording: the stream, the static scene, a batch of ticks as columns.

With :mod:`.rerun_layout` the only module that imports rerun (the optional ``view``
extra; ``docs/viewing.md``). Entities (all on the timelines ``sample``, the log's
sample number, and ``plant_time``, the sample's capture time on the plant's clock, s):

======================================  =============================================
``signals/<column>``                    one scalar series per run-log column (px, mm/s, px/s)
``timing/<column>``                     the timing and link columns (s, counts)
``world/camera``                        the camera's pose in the work frame (m)
``world/camera/image``                  its pinhole (px) and the frames (JPEG)
``world/camera/image/<point>``          hand, target, hand_true, target_true (image px)
``world/hand``, ``world/target``        the hand (the log's ``hand_*_mm``) and target (on z = 0), m
``world/<robot>/...``                   the URDF; ``world/joints/<joint>`` its joint transforms
                                        (the log's ``q_<joint>_rad``, ``q_<joint>_m``)
``events``                              the supervisor's stop and the verdicts (text)
``plant/state/*``, ``plant/command/*``  the plant's reports, the commands it received
======================================  =============================================

The plant side's recording (``hil-bench plant --record``, :meth:`RerunSink.send_plant`)
has the ``world/`` entities and ``events`` too, with ``sample`` the plant's report
number and ``plant_time`` its clock continued across sessions.

A series holds a value where the run log has a number (an empty or ``nan`` cell
is left out), so a series' sample count is the log's count of numbers in its
column. Image points are in rerun's image coordinates: the log's centred px
(x right, y up) shifted by half the image and y flipped.
"""

from __future__ import annotations

import sys
import uuid
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final, Literal

import numpy as np
import numpy.typing as npt
import rerun as rr

from hil_bench.errors import ConfigError
from hil_bench.runner.recording import (
    IMAGE_ENTITY,
    IMAGE_POINT_NAMES,
    TIMELINE_COLUMNS,
    RecordingScene,
    TickBatch,
    column_entity,
)
from hil_bench.runner.rerun_arrow import (
    TIMELINES,
    BoolArray,
    ComponentBatches,
    joint_motion,
    positions,
    strings,
)
from hil_bench.runner.rerun_layout import blueprint, plant_blueprint
from hil_bench.runner.rows import joint_columns
from hil_bench.types import FloatArray

if TYPE_CHECKING:
    from hil_bench.runner.plant_recording import PlantBatch
    from hil_bench.server.sample import PlantSample

__all__ = ["IMAGE_ENTITY", "IMAGE_POINTS", "RerunSink", "log_columns", "open_sink"]

APPLICATION_ID: Final = "hil-bench"

#: image point entity -> the run-log columns of its centred px (x, y), colour, radius px
IMAGE_POINTS: Final[dict[str, tuple[str, str, tuple[int, int, int], float]]] = {
    f"{IMAGE_ENTITY}/{name}": style
    for name, style in zip(
        IMAGE_POINT_NAMES,
        (
            ("hand_x_px", "hand_y_px", (230, 60, 40), 4.0),
            ("ref_x_px", "ref_y_px", (40, 90, 230), 4.0),
            ("true_hand_x_px", "true_hand_y_px", (255, 200, 0), 2.0),
            ("true_ref_x_px", "true_ref_y_px", (0, 200, 230), 2.0),
        ),
        strict=True,
    )
}
_WORLD_POINT_STYLE: Final = {
    "world/hand": ((230, 60, 40), 0.012),
    "world/target": ((40, 90, 230), 0.012),
}
#: the run-log columns of the hand's reported position, mm
HAND_COLUMNS: Final = ("hand_x_mm", "hand_y_mm", "hand_z_mm")
_FRUSTUM_M: Final = 0.25  # distance of the drawn image plane from the camera, m


def _timelines(
    columns: Mapping[str, npt.NDArray[Any]],
) -> tuple[npt.NDArray[np.int64], FloatArray]:
    """The ``sample`` (n,) and ``plant_time`` (n,) s of run-log columns: the capture time,
    or the loop's ``t_s`` where there is none."""
    sample = np.asarray(columns["sample"]).astype(np.int64)
    t_s = np.asarray(columns["t_s"], dtype=np.float64)
    capture_s = np.asarray(columns.get("capture_s", t_s), dtype=np.float64)
    return sample, np.where(np.isnan(capture_s), t_s, capture_s)


def _both_numbers(xy: FloatArray) -> npt.NDArray[np.bool_]:
    """Which rows of ``xy`` (n, k) have all k values, (n,)."""
    return np.asarray(~np.isnan(xy).any(axis=1), dtype=np.bool_)


def _stacked(columns: Mapping[str, npt.NDArray[Any]], names: Sequence[str]) -> FloatArray | None:
    """Columns ``names`` side by side, (n, k) float64; None where one is missing."""
    if not names or any(name not in columns for name in names):
        return None
    return np.stack([columns[name] for name in names], axis=1).astype(np.float64)


def _plant_joints(reports: Sequence[PlantSample], scene: RecordingScene) -> FloatArray | None:
    """The reports' joint positions (n, k) rad or m (NaN rows where a report has another
    number of joints than the scene's robot); None without a robot."""
    robot = scene.robot
    if robot is None:
        return None
    k = len(robot.joints)
    return np.array(
        [r.joints if len(r.joints) == k else (np.nan,) * k for r in reports], dtype=np.float64
    ).reshape(-1, k)


def _xy(points: Sequence[tuple[float, float] | None]) -> tuple[FloatArray, FloatArray]:
    """Image points as x (n,) and y (n,) px, NaN where a point is None."""
    xy = np.array([(np.nan, np.nan) if p is None else p for p in points], dtype=np.float64)
    return xy[:, 0], xy[:, 1]


def _plant_points(reports: Sequence[PlantSample]) -> dict[str, FloatArray]:
    """The reports' measured and true image points, as the run log's columns name them."""
    columns: dict[str, FloatArray] = {}
    points: dict[str, list[tuple[float, float] | None]] = {
        "hand": [r.hand_px for r in reports],
        "ref": [r.target_px for r in reports],
        "true_hand": [r.hand_px_true for r in reports],
        "true_ref": [r.target_px_true for r in reports],
    }
    for name, xy in points.items():
        columns[f"{name}_x_px"], columns[f"{name}_y_px"] = _xy(xy)
    return columns


def _plant_state(
    reports: Sequence[PlantSample], refused: Sequence[int], offsets_s: FloatArray, t_s: FloatArray
) -> dict[str, FloatArray]:
    """The series of the reports (``plant/state/<name>``): seqs, status bits, the velocity
    applied, mm/s, the hand, mm, the features' age, s, the commands refused so far."""
    capture_s = offsets_s + np.array([r.capture_time_s for r in reports], dtype=np.float64)
    applied = np.array([r.applied_velocity_mm_s for r in reports], dtype=np.float64)
    hand = np.array([r.hand_mm for r in reports], dtype=np.float64)
    columns = {
        "seq": np.array([r.seq for r in reports], dtype=np.float64),
        "status": np.array([int(r.status) for r in reports], dtype=np.float64),
        "applied_seq": np.array([r.last_applied_seq for r in reports], dtype=np.float64),
        "capture_age_s": t_s - capture_s,
        "refused": np.asarray(refused, dtype=np.float64),
    }
    for k, axis in enumerate("xyz"):
        columns[f"applied_v{axis}_mm_s"] = applied[:, k]
        columns[f"hand_{axis}_mm"] = hand[:, k]
    return columns


def log_columns(rows: Sequence[Mapping[str, object]]) -> dict[str, FloatArray]:
    """The numeric columns of some log rows, float64 (n,), NaN where a row has no number."""
    names = sorted(set().union(*rows))
    try:  # every cell a number (or blank): one conversion of the whole table
        table = np.array([tuple(map(row.get, names)) for row in rows], dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        pass
    else:
        by_column = np.ascontiguousarray(table.reshape(len(rows), len(names)).T)
        return dict(zip(names, by_column, strict=True))
    columns: dict[str, FloatArray] = {}
    for name in names:
        try:
            columns[name] = np.array([row.get(name) for row in rows], dtype=np.float64)
        except (TypeError, ValueError, OverflowError):  # text, or no float: not a series
            continue
    return columns


def open_sink(
    scene: RecordingScene,
    *,
    path: Path | None,
    view: bool,
    layout: Literal["run", "plant"] = "run",
) -> RerunSink:
    """A :class:`RerunSink` (its arguments), or a :class:`ConfigError` saying in one line
    why it could not be opened."""
    try:
        return RerunSink(scene, path=path, view=view, layout=layout)
    except Exception as exc:
        raise ConfigError(f"the recording could not be opened: {exc}") from None


class RerunSink:
    """One rerun recording of a run: to a file, to a viewer, or both.

    Args:
        scene: the static scene (camera, robot).
        path: write the recording to this ``.rrd`` file (None: no file).
        view: stream it to a viewer: the one listening on rerun's port, else a new one.
        layout: the blueprint: a run's (the paper's figures) or the plant server's.
    """

    def __init__(
        self,
        scene: RecordingScene,
        *,
        path: Path | None,
        view: bool,
        layout: Literal["run", "plant"] = "run",
    ) -> None:
        self.scene = scene
        self._joints: dict[str, Any] = {}
        self._tree: Any = None
        self._tree_error: str | None = None
        if scene.robot is not None:
            try:
                self._tree = rr.urdf.UrdfTree.from_file_path(
                    scene.robot.urdf_path, entity_path_prefix="world"
                )
            except Exception as exc:  # a URDF rerun cannot read: the rest of the scene stays
                self._tree_error = str(exc)
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
        sinks: list[Any] = []
        if path is not None:
            sinks.append(rr.FileSink(path))
        if view:
            viewer = Path(sys.executable).with_name("rerun")  # the venv's, not PATH's
            rr.spawn(
                connect=False,
                executable_path=str(viewer) if viewer.is_file() else None,
                recording=rec,
            )
            sinks.append(rr.GrpcSink())
        robot_entity = None if self._tree is None else f"world/{self._tree.name}"
        layout_of = plant_blueprint if layout == "plant" else blueprint
        rec.set_sinks(*sinks, default_blueprint=layout_of(scene, robot_entity))
        rec.send_recording_name(scene.name)
        self.rec = rec
        self._log_scene()

    # ----- the static scene -------------------------------------------------------
    def _log_scene(self) -> None:
        rec, camera = self.rec, self.scene.camera
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log(
            "world/camera",
            rr.Transform3D(
                translation=camera.position_mm / 1000.0,
                mat3x3=camera.rotation.T,  # camera frame -> work frame
            ),
            static=True,
        )
        rec.log(
            IMAGE_ENTITY,
            rr.Pinhole(
                focal_length=[camera.fx_px, camera.fy_px],
                width=camera.width_px,
                height=camera.height_px,
                camera_xyz=rr.ViewCoordinates.RDF,
                image_plane_distance=_FRUSTUM_M,
            ),
            static=True,
        )
        for entity, (_, _, colour, radius) in IMAGE_POINTS.items():
            rec.log(entity, rr.Points2D.from_fields(colors=[colour], radii=[radius]), static=True)
        for entity, (colour, radius_m) in _WORLD_POINT_STYLE.items():
            rec.log(entity, rr.Points3D.from_fields(colors=[colour], radii=[radius_m]), static=True)
        if self._tree_error is not None:
            text = f"robot not shown: {self._tree_error}"
            rec.log("events", rr.TextLog(text, level="WARN"), static=True)
        robot, tree = self.scene.robot, self._tree
        if robot is None or tree is None:
            return
        tree.log_urdf_to_recording(rec)
        rec.log(
            "world/robot_base",
            rr.Transform3D(
                translation=np.asarray(robot.base_position_mm, dtype=np.float64) / 1000.0,
                parent_frame="tf#/world",
                child_frame=tree.root_link().name,
            ),
            static=True,
        )
        for name in robot.joints:
            joint = tree.get_joint_by_name(name)
            if joint is not None:
                self._joints[name] = joint

    # ----- per batch --------------------------------------------------------------
    def _send(self, batches: ComponentBatches) -> None:
        for batch in batches.record_batches():
            self.rec.send_record_batch(batch, index=list(TIMELINES))

    def send_log(self, columns: Mapping[str, npt.NDArray[Any]]) -> None:
        """Send run-log columns (one array (n,) per column; NaN: no value): the series,
        the image points, the target's 3D point and the robot (:meth:`_add_log`)."""
        batches = ComponentBatches(*_timelines(columns))
        self._add_log(batches, columns)
        self._send(batches)

    def _add_log(self, batches: ComponentBatches, columns: Mapping[str, npt.NDArray[Any]]) -> None:
        """The series of run-log columns, the image points, the target on the work plane,
        the hand in 3D and the robot's joints (``hand_*_mm``, ``q_<joint>_<unit>``)."""
        self._add_series(batches, columns, column_entity)
        self._add_image_points(batches, columns)
        hands_mm = _stacked(columns, HAND_COLUMNS)
        robot = self.scene.robot
        joints = None if robot is None else _stacked(columns, joint_columns(robot))
        if hands_mm is not None:
            self._add_robot(batches, hands_mm, joints)

    @staticmethod
    def _add_series(
        batches: ComponentBatches,
        columns: Mapping[str, npt.NDArray[Any]],
        entity_of: Callable[[str], str],
    ) -> None:
        """A series per numeric column (at ``entity_of(name)``), where it holds a number."""
        for name, raw in columns.items():
            if name in TIMELINE_COLUMNS or raw.dtype.kind not in "iuf":
                continue
            values = raw.astype(np.float64)
            numbers: BoolArray = ~np.isnan(values)
            if numbers.any():
                batches.scalars(numbers, entity_of(name), values[numbers])

    def _add_image_points(
        self, batches: ComponentBatches, columns: Mapping[str, npt.NDArray[Any]]
    ) -> None:
        """The image points of :data:`IMAGE_POINTS`' columns, and the target on the work plane."""
        camera = self.scene.camera
        half_w, half_h = camera.width_px / 2.0, camera.height_px / 2.0
        for entity, (x_col, y_col, _, _) in IMAGE_POINTS.items():
            xy = _stacked(columns, (x_col, y_col))
            if xy is None:
                continue
            both = _both_numbers(xy)
            if both.any():
                image_xy = np.stack([xy[both, 0] + half_w, half_h - xy[both, 1]], axis=1)
                batches.points(both, entity, image_xy)
        target = _stacked(columns, ("true_ref_x_px", "true_ref_y_px"))
        if target is None:
            target = _stacked(columns, ("ref_x_px", "ref_y_px"))
        if target is not None:
            both = _both_numbers(target)
            if both.any():
                batches.points(both, "world/target", self._on_work_plane_m(target[both]))

    def _on_work_plane_m(self, xy_px: FloatArray) -> FloatArray:
        """Where the rays through centred px (n, 2) meet the work plane z = 0, (n, 3) m."""
        camera = self.scene.camera
        sx = -camera.fx_px if camera.mirrored else camera.fx_px
        rays = np.stack(
            [xy_px[:, 0] / sx, -xy_px[:, 1] / camera.fy_px, np.ones(len(xy_px))], axis=1
        )
        directions = rays @ camera.rotation  # each row: rotation.T @ ray
        centre = camera.position_mm
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -centre[2] / directions[:, 2]
        points = centre + s[:, None] * directions
        return np.asarray(points / 1000.0, dtype=np.float64)

    def send_frames(
        self, rows: Sequence[int], jpegs: Sequence[bytes], columns: Mapping[str, npt.NDArray[Any]]
    ) -> None:
        """Send JPEG frames, each at run-log row ``rows[k]`` of ``columns``."""
        if not rows:
            return
        index = np.asarray(rows, dtype=np.intp)
        sample, plant_time_s = _timelines(columns)
        self.rec.send_columns(
            IMAGE_ENTITY,
            indexes=[
                rr.TimeColumn(TIMELINES[0], sequence=sample[index]),
                rr.TimeColumn(TIMELINES[1], duration=plant_time_s[index]),
            ],
            columns=rr.EncodedImage.columns(
                blob=list(jpegs), media_type=["image/jpeg"] * len(index)
            ),
        )

    def send_ticks(self, batch: TickBatch) -> None:
        """Send a batch of a live run: its log rows, frames, joints and hand position."""
        columns = log_columns(batch.rows)
        if "sample" not in columns or "t_s" not in columns:
            return
        self.send_log(columns)
        if batch.frames:
            self.send_frames(
                [row - batch.first_row for row, _ in batch.frames],
                [data for _, data in batch.frames],
                columns,
            )

    def _add_robot(
        self, batches: ComponentBatches, hands_mm: FloatArray, joints: FloatArray | None
    ) -> None:
        """The hand in 3D (``world/hand``) at the rows of ``hands_mm`` (n, 3) mm that hold
        it, and the joint transforms at the rows of ``joints`` (n, k) rad or m that hold
        all k (NaN: not reported)."""
        hand_rows = _both_numbers(hands_mm)
        if hand_rows.any():
            batches.points(hand_rows, "world/hand", hands_mm[hand_rows] / 1e3)
        if joints is not None:
            joint_rows = _both_numbers(joints)
            if joint_rows.any():
                self._add_joints(batches, joint_rows, joints[joint_rows])

    def send_plant(self, batch: PlantBatch) -> None:
        """Send a batch of the plant side (``hil-bench plant --record``): its state reports
        (``plant/state/*``, the image points, the hand, target and joints in 3D), the
        commands it accepted (``plant/command/*``, at their arrival) and its events."""
        reports = batch.reports
        if reports:
            n = len(reports)
            sample = np.arange(batch.first_sample, batch.first_sample + n, dtype=np.int64)
            offsets_s = np.asarray(batch.offsets_s, dtype=np.float64)
            t_s = offsets_s + np.array([r.plant_time_s for r in reports], dtype=np.float64)
            batches = ComponentBatches(sample, t_s)
            self._add_image_points(batches, _plant_points(reports))
            state = _plant_state(reports, batch.refused, offsets_s, t_s)
            self._add_series(batches, state, lambda name: f"plant/state/{name}")
            hands_mm = _stacked(state, HAND_COLUMNS)  # (the state's own hand columns)
            if hands_mm is not None:
                self._add_robot(batches, hands_mm, _plant_joints(reports, self.scene))
            self._send(batches)
        if batch.commands:
            sample = np.array([c[0] for c in batch.commands], dtype=np.int64)
            t_s = np.array([c[1] for c in batch.commands], dtype=np.float64)
            batches = ComponentBatches(sample, t_s)
            columns = {"seq": np.array([c[2] for c in batch.commands], dtype=np.float64)}
            setpoints = np.array([c[3] for c in batch.commands], dtype=np.float64)
            for k, axis in enumerate("xyz"):
                columns[f"v{axis}_mm_s"] = setpoints[:, k]
            self._add_series(batches, columns, lambda name: f"plant/command/{name}")
            self._send(batches)
        for sample_k, t_k, text, level in batch.events:
            self.send_event(sample_k, t_k, text, level)

    def _add_joints(self, batches: ComponentBatches, mask: BoolArray, joints: FloatArray) -> None:
        """The robot's joint transforms at ``mask``'s rows (``joints`` (m, k) rad or m)."""
        robot = self.scene.robot
        if robot is None or not self._joints or joints.shape[1] != len(robot.joints):
            return
        n = len(joints)
        for k, name in enumerate(robot.joints):
            joint = self._joints.get(name)
            if joint is None:
                continue
            translation, rotation = joint_motion(joint, joints[:, k])
            entity = f"world/joints/{name}"
            columns = [
                ("translation", "Translation3D", positions(translation)),
                ("quaternion", "RotationQuat", positions(rotation)),
                ("parent_frame", "TransformFrameId", strings(joint.parent_link, n)),
                ("child_frame", "TransformFrameId", strings(joint.child_link, n)),
            ]
            for component, component_type, values in columns:
                batches.add(mask, entity, "Transform3D", component, component_type, values)

    def send_stop(self, reason: str, message: str, sample: int | None) -> None:
        """Log the supervisor's stop (``reason``, ``message``) at ``sample`` (``events``)."""
        rec = self.rec
        rec.set_time("sample", sequence=0 if sample is None else sample)
        text = f"supervisor stopped the run: {reason}: {message}"
        rec.log("events", rr.TextLog(text, level="ERROR"))
        rec.reset_time()

    def send_event(self, sample: int, plant_time_s: float, text: str, level: str) -> None:
        """Log one line ``text`` (``level``: INFO, WARN, ERROR) at ``sample`` and
        ``plant_time_s`` s (``events``)."""
        rec = self.rec
        rec.set_time("sample", sequence=sample)
        rec.set_time("plant_time", duration=plant_time_s)
        rec.log("events", rr.TextLog(text, level=level))
        rec.reset_time()

    def send_events(
        self, meta: Mapping[str, Any], last_sample: int | None, *, supervisor: bool = True
    ) -> None:
        """Log the run's end from ``meta`` (meta.json): how it ended, the supervisor's stop
        (unless ``supervisor`` is False: already logged as it happened), each verdict, at
        the last sample (``events``)."""
        rec = self.rec
        reason = meta.get("stop_reason", "killed (no stop_reason in meta.json)")
        stop = meta.get("supervisor")
        if supervisor and isinstance(stop, Mapping):
            self.send_stop(str(stop.get("reason")), str(stop.get("message")), last_sample)
        rec.set_time("sample", sequence=0 if last_sample is None else last_sample)
        rec.log("events", rr.TextLog(f"run ended: {reason}", level="INFO"))
        for verdict in meta.get("verdicts") or []:
            if not isinstance(verdict, Mapping):
                continue
            passed = bool(verdict.get("passed"))
            text = (
                f"expect {verdict.get('name')}: {verdict.get('measured')} "
                f"(limit {verdict.get('limit')} {verdict.get('unit', '')}) "
                f"{'pass' if passed else 'FAIL'}"
            )
            rec.log("events", rr.TextLog(text, level="INFO" if passed else "ERROR"))
        rec.reset_time()

    def start_flush(self) -> None:
        """Start writing out what was logged so far, without waiting for it."""
        self.rec.flush(timeout_sec=0.0)

    def close(self) -> None:
        """Flush everything to the file and the viewer, and close them."""
        self.rec.flush()
        self.rec.disconnect()
