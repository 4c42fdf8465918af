"""The plant: a PyBullet robot seen by a fixed camera, driven by Cartesian hand velocity.

Work frame: the robot base frame's axes, origin on the robot's base axis at the height
of the work plane (z = 0 for the shipped robots). All public positions are mm, image
points are centred px (x right, y up), velocities mm/s, times s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hil_bench.errors import ConfigError, FeatureNotFoundError, LimitError
from hil_bench.plant.config import PlantConfig, RenderMode
from hil_bench.plant.motion import (
    clamp_speed,
    clamp_to_box,
    dls_rates,
    finite_vector3,
    resolve_joint_rates,
)
from hil_bench.plant.noise import ImageNoise
from hil_bench.plant.targets import TargetPath, is_static
from hil_bench.plant.world import RobotWorld
from hil_bench.types import FloatArray, JacobianRows, PixelXY, Vector3
from hil_bench.vision.detect import HAND_MARKER, TARGET, ColourFeature, Frame, detect_feature_px
from hil_bench.vision.render import Renderer
from robots import robot_description

_DRIFT_GAIN_PER_CHUNK = 0.5  # fraction of the position lag corrected per rate update
_RESOLVE_PERIOD_S = 0.02  # longest time joint rates are held before they are resolved again
_IK_TOLERANCE_MM = 0.01
_MAX_JOINT_STEP = 0.03  # rad (or m): a chunk whose joints move further is cut to one physics step
_MAX_MARCH_STEPS = 24  # the most steps march_to_limit takes
_IK_ITERATIONS = 200


@dataclass(slots=True)
class Measurement:
    """One sample: measured hand and target px (x, y), the truth, the noise, the clock.

    Built every tick, so a plain slotted dataclass: a frozen one's ``__init__`` costs
    about 8 times as much (issue 16). Treat it as read-only.
    """

    hand_px: PixelXY | None
    target_px: PixelXY | None
    hand_true_px: PixelXY
    noise_px: PixelXY
    sample_index: int
    time_s: float


@dataclass(frozen=True, slots=True)
class SceneSnapshot:
    """What a frame of the plant shows: the joints and the target at one plant time.

    Taken in microseconds (:meth:`Plant.snapshot`), so a server can take it under its
    lock and render it elsewhere (:class:`~hil_bench.plant.render_process.RenderProcess`).

    Attributes:
        time_s: plant time of the snapshot, s.
        joints: driven joint positions (n,), rad (prismatic joints in m).
        target_mm: the target's position on the work plane (3,), mm.
    """

    time_s: float
    joints: tuple[float, ...]
    target_mm: Vector3


def _detected(
    frame: Frame,
    feature: ColourFeature,
    occluder: ColourFeature | None = None,
) -> PixelXY | None:
    """``feature``'s centred px in ``frame``, or None where it is not found."""
    try:
        p = detect_feature_px(frame, feature, occluder)
    except FeatureNotFoundError:
        return None
    return float(p[0]), float(p[1])


def _vector3(values: Sequence[float] | FloatArray) -> Vector3:
    """Three plain floats from a (3,) sequence or array; ValueError if not 3."""
    x, y, z = (float(v) for v in values)
    return x, y, z


class Plant:
    """A robot, a camera and a target in its own PyBullet DIRECT client."""

    def __init__(self, config: PlantConfig | None = None) -> None:
        self.config = config or PlantConfig()
        cfg = self.config
        self.robot = robot_description(cfg.robot)
        self.camera = cfg.camera
        self.box_min_mm = np.asarray(cfg.workspace_min_mm or self.robot.workspace_min_mm, float)
        self.box_max_mm = np.asarray(cfg.workspace_max_mm or self.robot.workspace_max_mm, float)
        if np.any(self.box_min_mm >= self.box_max_mm):
            raise ConfigError("workspace_min_mm must be below workspace_max_mm on every axis")
        self.max_speed_mm_s = cfg.max_speed_mm_s or self.robot.max_speed_mm_s
        self._target_path: TargetPath = cfg.target
        self._target_static = is_static(cfg.target)
        self._world = RobotWorld(self.robot, cfg.physics_step_s, cfg.gravity, gui=cfg.gui)
        if not cfg.render_robot:
            self._world.hide_robot()
        self._renderer = Renderer(self.camera, self._world.client_id)
        self._noise = ImageNoise(cfg.noise_sigma_px, cfg.noise_clip_px, cfg.seed)
        self.time_s = 0.0
        self.sample_index = 0
        self._last_velocity_mm_s: Vector3 = (0.0, 0.0, 0.0)
        self._noise_px: tuple[float, float] = (0.0, 0.0)
        self._frame_period_s = None if cfg.camera_rate_hz is None else 1.0 / cfg.camera_rate_hz
        self._next_frame_s = 0.0  # plant time the camera's next frame is due
        self._last_seen: Measurement | None = None  # the current frame's measurement
        self._target_mm = np.zeros(3)
        self._target_point_mm: Vector3 = (0.0, 0.0, 0.0)
        self._target_px: PixelXY = (0.0, 0.0)
        self._target_key_px: tuple[float, float] | None = None
        self._kinematic = cfg.dynamics == "kinematic"
        joints = self._world.joints
        self._urdf_lower = [float(v) for v in joints.lower]
        self._urdf_upper = [float(v) for v in joints.upper]
        self._branch = tuple(self.robot.joints.index(n) for n in self.robot.branch_joints)
        # the limits Cartesian motion keeps to: the URDF's, narrowed on each branch joint
        self._joint_lower, self._joint_upper = list(self._urdf_lower), list(self._urdf_upper)
        self._joint_max_rate = [float(v) for v in joints.max_rate]
        self._unlimited_rates = [math.inf] * len(self._joint_max_rate)
        self._last_rates = [0.0] * len(self._urdf_lower)
        self._no_growth = [0.0] * len(self._urdf_lower)
        self._last_speed_mm_s = 0.0
        self._stall_distance_mm = math.inf
        self._box_min = _vector3(self.box_min_mm)
        self._box_max = _vector3(self.box_max_mm)
        q_rest = np.asarray(self.robot.rest_positions, dtype=np.float64)
        self._world.set_joint_positions(q_rest)
        self._keep_branch(q_rest)
        self._restart_clock()

    # ----- state -------------------------------------------------------------------
    @property
    def client_id(self) -> int:
        """This plant's own PyBullet client id."""
        return self._world.client_id

    def hand_position_mm(self) -> Vector3:
        """The hand point W (x, y, z) mm in the work frame."""
        x, y, z = self._world.hand_point_m()
        return x * 1000.0, y * 1000.0, z * 1000.0

    def target_position_mm(self) -> Vector3:
        """Where the target object is (x, y, z) mm, on the work plane."""
        return self._target_point_mm

    def hand_image_px(self) -> PixelXY:
        """The true (noise-free) image of the hand point, px."""
        return self.camera.project_point_mm(self.hand_position_mm())

    def target_image_px(self) -> PixelXY:
        """The true image of the target, px (the path's value at this sample; projected
        when the target moves)."""
        return self._target_px

    def substeps_for(self, period_s: float) -> int:
        """Physics steps per control period: ``round(period_s / physics_step_s)``, at least 1."""
        return max(1, round(period_s / self.config.physics_step_s))

    # ----- resets ------------------------------------------------------------------
    def _restart_clock(self) -> None:
        self.time_s = 0.0
        self.sample_index = 0
        self._noise.reset()
        self._noise_px = (0.0, 0.0)
        self._next_frame_s = 0.0
        self._last_seen = None
        self._last_velocity_mm_s = (0.0, 0.0, 0.0)
        self._world.command_joint_rates(np.zeros(len(self._world.joints.indices)))
        self._place_target()

    @property
    def target_path(self) -> TargetPath:
        """The target's path; assigning it is :meth:`set_target_path`."""
        return self._target_path

    @target_path.setter
    def target_path(self, path: TargetPath) -> None:
        self.set_target_path(path)

    def set_target_path(self, path: TargetPath) -> None:
        """Follow a new target path from the current sample on."""
        self._target_path = path
        self._target_static = is_static(path)
        self._target_key_px = None
        self._place_target()

    def _place_target(self) -> None:
        if self._target_static and self._target_key_px is not None:
            return  # placed, and it never moves
        p_px = self._target_path.image_px(self.time_s, self.sample_index)
        key = (float(p_px[0]), float(p_px[1]))
        if key == self._target_key_px:  # a target that did not move is not placed again
            return
        self._target_key_px = key
        self._target_mm = self.camera.backproject_px(p_px, self.config.work_plane_z_mm)
        self._target_point_mm = _vector3(self._target_mm)
        self._target_px = self.camera.project_point_mm(self._target_point_mm)
        self._world.place_target_mm(self._target_mm)

    def reset_hand_mm(self, xyz_mm: npt.ArrayLike) -> FloatArray:
        """Put the hand at ``xyz_mm`` (3,) by inverse kinematics; restart time and target.

        Returns the joint positions. Raises :class:`LimitError` if the point is outside
        the workspace box or cannot be reached within the joint limits.
        """
        goal = np.asarray(xyz_mm, dtype=np.float64)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise LimitError(f"reset position must be 3 finite numbers in mm, got {xyz_mm!r}")
        if np.any(goal < self.box_min_mm - 1e-9) or np.any(goal > self.box_max_mm + 1e-9):
            raise LimitError(f"reset position {goal} mm is outside the workspace box")
        seeds = (self.robot.rest_positions, *self.robot.ik_seeds)
        best_q, best_miss_mm = None, np.inf
        for seed in seeds:
            q, miss_mm = self._solve_ik(goal, np.asarray(seed, dtype=np.float64))
            if miss_mm < best_miss_mm:
                best_q, best_miss_mm = q, miss_mm
            if miss_mm < _IK_TOLERANCE_MM:
                break
        assert best_q is not None
        self._world.set_joint_positions(best_q)
        if best_miss_mm >= _IK_TOLERANCE_MM:
            raise LimitError(
                f"hand position {goal} mm is not reachable (misses by {best_miss_mm:.2f} mm)"
            )
        q = best_q
        margin = self.robot.branch_margin_rad
        for i in self._branch:
            if abs(q[i]) < margin:
                raise LimitError(
                    f"hand position {goal} mm needs {self.robot.joints[i]} at {q[i]:.3f} rad, "
                    f"within {margin} rad of its straight-arm singularity"
                )
        self._keep_branch(q)
        self._restart_clock()
        return q

    def _keep_branch(self, q: Sequence[float] | FloatArray) -> None:
        """Narrow each branch joint's motion limits to the side of 0 that ``q`` is on."""
        margin = self.robot.branch_margin_rad
        for i in self._branch:
            if q[i] < 0.0:
                self._joint_lower[i] = self._urdf_lower[i]
                self._joint_upper[i] = min(self._urdf_upper[i], -margin)
            else:
                self._joint_lower[i] = max(self._urdf_lower[i], margin)
                self._joint_upper[i] = self._urdf_upper[i]
        self._last_rates = [0.0] * len(self._last_rates)
        self._last_speed_mm_s = 0.0
        self._stall_distance_mm = math.inf

    def _time_to_limit_s(
        self, q: Sequence[float], qdot: Sequence[float], qddot: Sequence[float]
    ) -> float:
        """The shortest time, s, in which a joint at rate ``qdot`` reaches its motion limit,
        its rate growing at ``qddot`` where it grows towards the limit (a joint slowing
        down is taken at its rate now: the prediction never runs long)."""
        soonest_s = math.inf
        for qi, rate, growth, lo, hi in zip(
            q, qdot, qddot, self._joint_lower, self._joint_upper, strict=True
        ):
            if rate > 0.0:
                gap, speed, accel = max(hi - qi, 0.0), rate, growth
            elif rate < 0.0:
                gap, speed, accel = max(qi - lo, 0.0), -rate, -growth
            else:
                continue
            if accel > 0.0:  # gap = speed t + accel t^2 / 2
                left_s = 2.0 * gap / (speed + math.sqrt(speed * speed + 2.0 * accel * gap))
            else:
                left_s = gap / speed
            if left_s < soonest_s:
                soonest_s = left_s
        return soonest_s

    def march_to_limit(self, direction: Vector3, lookahead_mm: float, steps: int = 6) -> float:
        """Where the joints' motion limits first stop or turn the hand moving along the
        unit vector ``direction`` (3,) from here, looking ``lookahead_mm`` ahead: the
        distance travelled along it, mm (inf if it gets that far).

        The plant's own rate resolution, marched in straight steps of
        ``lookahead_mm / steps`` or shorter (no joint moves more than ``_MAX_JOINT_STEP``
        in one, so the march follows the arm near a singularity); the limit is where a
        step's displacement strays from its straight one by more than 10 % of it.
        """
        world = self._world
        q = list(world.joint_position_tuple())
        unlimited = self._unlimited_rates
        travelled_mm = 0.0
        for _ in range(_MAX_MARCH_STEPS):
            step_mm = min(lookahead_mm / steps, lookahead_mm - travelled_mm)
            step_m = (
                direction[0] * step_mm / 1e3,
                direction[1] * step_mm / 1e3,
                direction[2] * step_mm / 1e3,
            )
            rows = world.hand_jacobian_rows(q)
            dq = resolve_joint_rates(
                rows, step_m, q, self._joint_lower, self._joint_upper, unlimited, 1.0
            )
            largest = max(abs(d) for d in dq)
            if largest > _MAX_JOINT_STEP:  # a shorter step; its limits are checked again
                k = _MAX_JOINT_STEP / largest
                step_mm *= k
                step_m = (step_m[0] * k, step_m[1] * k, step_m[2] * k)
                dq = resolve_joint_rates(
                    rows, step_m, q, self._joint_lower, self._joint_upper, unlimited, 1.0
                )
            moved = [1e3 * sum(c * r for c, r in zip(row, dq, strict=True)) for row in rows]
            straight = (direction[0] * step_mm, direction[1] * step_mm, direction[2] * step_mm)
            if math.dist(moved, straight) > 0.1 * step_mm:
                along_mm = (
                    moved[0] * direction[0] + moved[1] * direction[1] + moved[2] * direction[2]
                )
                return travelled_mm + max(along_mm, 0.0)
            travelled_mm += step_mm
            q = [qi + d for qi, d in zip(q, dq, strict=True)]
            if travelled_mm >= lookahead_mm - 1e-9:
                return math.inf
        # out of steps short of the lookahead (joints too fast for straight motion, as
        # near a singularity): as far as it got is as far as it is known to be free
        return travelled_mm

    @property
    def stall_distance_mm(self) -> float:
        """How far the hand would still move at the last period's joint rates before a
        joint reaches its motion limit, mm (a linear prediction; inf if no joint moves
        towards one). The servo session brakes on it, as on the workspace box."""
        return self._stall_distance_mm

    def _solve_ik(self, goal_mm: FloatArray, q: FloatArray) -> tuple[FloatArray, float]:
        """Damped least squares IK from ``q``; returns (joints, remaining miss in mm)."""
        world, joints = self._world, self._world.joints
        miss_mm = np.inf
        for _ in range(_IK_ITERATIONS):
            world.set_joint_positions(q)
            error_m = (goal_mm - np.array(self.hand_position_mm())) / 1000.0
            miss_mm = float(np.linalg.norm(error_m)) * 1000.0
            if miss_mm < _IK_TOLERANCE_MM:
                break
            step = np.array(dls_rates(world.hand_jacobian_rows(q), error_m.tolist(), damping=0.02))
            q = np.clip(q + step, joints.lower, joints.upper)
        return q, miss_mm

    def reset_hand_px(self, p_px: npt.ArrayLike, z_mm: float | None = None) -> FloatArray:
        """Put the hand where its image is ``p_px`` (2,), on the plane z = ``z_mm``
        (default the work plane), back-projected through the plant's own camera."""
        plane = self.config.work_plane_z_mm if z_mm is None else z_mm
        point = self.camera.backproject_px(p_px, plane)
        return self.reset_hand_mm(point)

    # ----- motion ------------------------------------------------------------------
    def apply_velocity(
        self, velocity_mm_s: Sequence[float] | FloatArray, period_s: float
    ) -> Vector3:
        """Drive the hand at U (3,) mm/s for one control period of whole physics steps.

        U is clamped to the speed limit and to the workspace box; joints stop at their
        position limits (a branch joint short of its straight-arm singularity, see
        ``branch_joints``) and are slowed to their rate limits; with kinematic dynamics the
        hand's speed, the path correction included, never exceeds the limit (physics:
        within about 1 %, the motors follow the joints' arcs). Returns the realised mean
        hand velocity (x, y, z) mm/s over the period. Raises :class:`LimitError` if U or
        ``period_s`` is not finite.
        """
        command = finite_vector3(velocity_mm_s, "velocity (mm/s)")
        if not (math.isfinite(period_s) and period_s > 0):
            raise LimitError(f"period_s must be finite and > 0, got {period_s!r}")
        world = self._world
        dt_s = self.config.physics_step_s
        n_steps = self.substeps_for(period_s)
        command = clamp_speed(command, self.max_speed_mm_s)
        start_mm = hand_mm = self.hand_position_mm()
        reference_mm = start_mm
        # joint rates are resolved once per chunk of at most _RESOLVE_PERIOD_S and held
        # over it: integrated exactly (kinematic) or by the joint velocity motors over
        # its physics steps (physics), as a robot's servo holds them over its cycle
        chunk_steps = max(1, min(n_steps, round(_RESOLVE_PERIOD_S / dt_s)))
        done = 0
        while done < n_steps:
            steps = min(chunk_steps, n_steps - done)
            chunk_s = steps * dt_s
            q = world.joint_position_tuple()
            rows = world.hand_jacobian_rows(q)
            while True:
                v_mm_s = clamp_to_box(command, reference_mm, self._box_min, self._box_max, chunk_s)
                gain = _DRIFT_GAIN_PER_CHUNK / chunk_s
                pulled = clamp_speed(  # the command plus a pull back onto the reference path
                    (
                        v_mm_s[0] + gain * (reference_mm[0] - hand_mm[0]),
                        v_mm_s[1] + gain * (reference_mm[1] - hand_mm[1]),
                        v_mm_s[2] + gain * (reference_mm[2] - hand_mm[2]),
                    ),
                    self.max_speed_mm_s,
                )
                qdot = resolve_joint_rates(
                    rows,
                    [pulled[0] / 1000.0, pulled[1] / 1000.0, pulled[2] / 1000.0],
                    q,
                    self._joint_lower,
                    self._joint_upper,
                    self._joint_max_rate,
                    chunk_s,
                )
                if steps == 1 or max(abs(r) for r in qdot) * chunk_s <= _MAX_JOINT_STEP:
                    break
                # fast joints (near a singularity) carry the hand along arcs, not the
                # straight step their rates were resolved for: resolve every physics step
                steps, chunk_s = 1, dt_s
            reference_mm = (
                reference_mm[0] + v_mm_s[0] * chunk_s,
                reference_mm[1] + v_mm_s[1] * chunk_s,
                reference_mm[2] + v_mm_s[2] * chunk_s,
            )
            if self._kinematic:
                before = q
                q = tuple(  # a joint outside its motion range may only move back
                    min(max(qi + rate * chunk_s, lo), hi) if lo <= qi <= hi else qi + rate * chunk_s
                    for qi, rate, lo, hi in zip(
                        q, qdot, self._joint_lower, self._joint_upper, strict=True
                    )
                )
                world.set_joint_positions(q)
                reached = self.hand_position_mm()
                # the joints' arcs over a chunk can carry the hand a little further than
                # its resolved rate says: never faster than the speed limit
                moved_mm = math.dist(reached, hand_mm)
                allowed_mm = self.max_speed_mm_s * chunk_s
                if moved_mm > allowed_mm:
                    k = allowed_mm / moved_mm
                    q = tuple(qi + (new - qi) * k for qi, new in zip(before, q, strict=True))
                    world.set_joint_positions(q)
                    reached = self.hand_position_mm()
                hand_mm = reached
            else:
                world.command_joint_rates(qdot)
                for _ in range(steps):
                    world.step()
                hand_mm = self.hand_position_mm()
            done += steps
        if not self._kinematic:
            world.command_joint_rates([0.0] * len(qdot))
            q = world.joint_position_tuple()
        elapsed_s = n_steps * dt_s
        applied = (
            (hand_mm[0] - start_mm[0]) / elapsed_s,
            (hand_mm[1] - start_mm[1]) / elapsed_s,
            (hand_mm[2] - start_mm[2]) / elapsed_s,
        )
        # the joint rates' growth at this hand speed (the arm's geometry, as near a
        # singularity), not the growth that comes from the hand speeding up
        speed = math.hypot(*applied)
        last_speed, self._last_speed_mm_s = self._last_speed_mm_s, speed
        if last_speed > 0.0 and speed > 0.0:
            k = speed / last_speed
            growth = [  # (a joint that turned has no growth to speak of)
                (new - old * k) / elapsed_s if new * old > 0.0 else 0.0
                for new, old in zip(qdot, self._last_rates, strict=True)
            ]
        else:
            growth = self._no_growth
        self._last_rates = qdot
        left_s = self._time_to_limit_s(q, qdot, growth)
        self._stall_distance_mm = math.inf if left_s == math.inf else left_s * speed
        self.time_s += elapsed_s
        self.sample_index += 1
        self._last_velocity_mm_s = applied
        self._place_target()
        return applied

    # ----- vision ------------------------------------------------------------------
    @property
    def newest_frame_s(self) -> float:
        """Plant time of the camera's newest frame, s: now, unless ``camera_rate_hz``
        models a slower camera whose last frame was taken earlier."""
        last = self._last_seen  # (kept only where a frame period is modelled)
        return last.time_s if last is not None else self.time_s

    def snapshot(self) -> SceneSnapshot:
        """The state a frame of this plant shows now (see :class:`SceneSnapshot`)."""
        return SceneSnapshot(self.time_s, self._world.joint_position_tuple(), self._target_point_mm)

    def show(self, snapshot: SceneSnapshot) -> None:
        """Put this plant's joints and target where ``snapshot`` has them (a render-only
        plant: its motion state, time and noise are not touched)."""
        self._world.set_joint_positions(snapshot.joints)
        if snapshot.target_mm != self._target_point_mm:
            self._target_point_mm = snapshot.target_mm
            self._target_mm = np.asarray(snapshot.target_mm, dtype=np.float64)
            self._world.place_target_mm(self._target_mm)

    def render_frame(self) -> npt.NDArray[np.uint8]:
        """The camera's current view, (H, W, 3) uint8 RGB."""
        self._world.sync_marker()
        return self._renderer.render()

    def observe(self, mode: RenderMode | None = None) -> Measurement:
        """Measure hand and target px, adding the seeded noise to the hand.

        ``mode`` "analytic" projects the known positions; "rendered" renders a frame and
        detects both features in it. Each feature is measured on its own: one outside
        the image or not detected is None (a target out of view does not hide the hand).

        With ``camera_rate_hz`` a camera slower than the samples is modelled: between
        its frames this returns the measurement of the last frame again (its
        ``time_s`` is that frame's capture time; its noise is not drawn again).
        """
        period_s = self._frame_period_s
        if period_s is not None:
            last = self._last_seen
            if last is not None and self.time_s < self._next_frame_s - 1e-9:
                return last
            due_s = self._next_frame_s + period_s  # keeps the phase: the mean rate is the rate
            self._next_frame_s = due_s if due_s > self.time_s + 1e-9 else self.time_s + period_s
            self._last_seen = self._measure(mode)
            return self._last_seen
        return self._measure(mode)

    def _measure(self, mode: RenderMode | None) -> Measurement:
        mode = mode or self.config.render_mode
        hand_true = self.camera.project_point_mm(self.hand_position_mm())
        hand_measured: PixelXY | None
        target: PixelXY | None
        if mode == "analytic":
            hand_measured = hand_true if self.camera.in_image(hand_true) else None
            target = self._target_px if self.camera.in_image(self._target_px) else None
        elif mode == "rendered":
            frame = self.render_frame()
            hand_measured = _detected(frame, HAND_MARKER)
            target = _detected(frame, TARGET, occluder=HAND_MARKER)
        else:
            raise ConfigError(f"unknown observation mode {mode!r}")
        self._noise_px = noise = self._noise.sample_pair_px()
        return Measurement(
            hand_px=None
            if hand_measured is None
            else (hand_measured[0] + noise[0], hand_measured[1] + noise[1]),
            target_px=target,
            hand_true_px=hand_true,
            noise_px=noise,
            sample_index=self.sample_index,
            time_s=self.time_s,
        )

    # ----- ground truth ------------------------------------------------------------
    def true_image_jacobian_px_per_mm(self) -> JacobianRows:
        """J(W) of eq. (19) at the current hand position, two rows of three, px/mm."""
        return self.camera.jacobian_rows_px_per_mm(self.hand_position_mm())

    def joint_positions(self) -> tuple[float, ...]:
        """Driven joint positions (n,) as plain floats: rad, or m for prismatic joints."""
        return self._world.joint_position_tuple()

    @property
    def last_applied_velocity_mm_s(self) -> Vector3:
        """The realised hand velocity (x, y, z) mm/s of the last :meth:`apply_velocity`."""
        return self._last_velocity_mm_s

    def close(self) -> None:
        """Release the PyBullet client (idempotent)."""
        self._world.close()

    def __enter__(self) -> Plant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
