"""The sim driver: the PyBullet plant in-process, behind the driver interface.

Two time modes:

* ``lockstep`` -- plant time moves only on :meth:`~drivers.base.Driver.advance`,
  by exactly one period per tick, holding the last command (zero-order hold);
  as fast as the machine allows, deterministic for a seed.
* ``realtime`` -- plant time follows the wall clock: before each read and each
  write the plant is advanced by the whole physics steps that elapsed since the
  driver was activated, under the command that was in force, so the loop's
  pacing (and its lateness) shows up in the plant as it would on a robot.

Observation modes: ``analytic`` projects the hand and target through the camera
model; ``rendered`` renders a TinyRenderer frame and detects both markers with
OpenCV inside the driver, like a smart camera (``deliver_frames=True`` also
passes the frame on). The plant's seeded image noise is added to the hand in
both modes, so the two differ only by rendering and detection. A marker that
is not visible gives ``hand_px`` and ``target_px`` of ``None``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError, FeatureNotFoundError
from hil_bench.plant import Plant, PlantConfig
from hil_bench.plant.targets import (
    CircleTarget,
    JumpTarget,
    StaticTarget,
    TargetPath,
    read_csv_path,
)
from hil_bench.scenarios.schema import PlantSpec, Scenario

from .base import Driver
from .registry import DriverSpec
from .types import Command, Observation, RobotState, RobotStatus, Truth, Vector3

__all__ = ["SimDriver", "plant_config_from_scenario", "target_path_from_spec"]

_ZERO3: Vector3 = (0.0, 0.0, 0.0)


def target_path_from_spec(plant: PlantSpec, base_dir: Path | None = None) -> TargetPath:
    """The plant's target path for a scenario's ``[plant].target``."""
    spec = plant.target
    if spec.kind == "static":
        return StaticTarget(spec.position_px)
    if spec.kind == "circle":
        return CircleTarget(spec.radius_px, spec.tau_s, spec.centre_px)
    if spec.kind == "jumps":
        return JumpTarget(tuple(zip(spec.at_samples, spec.positions_px, strict=True)))
    path = Path(spec.path)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return read_csv_path(path)


def physics_step_for(period_s: float, max_step_s: float) -> float:
    """The longest physics step of at most ``max_step_s`` that divides ``period_s`` exactly."""
    return period_s / math.ceil(period_s / max_step_s - 1e-9)


def plant_config_from_scenario(scenario: Scenario, base_dir: Path | None = None) -> PlantConfig:
    """The :class:`PlantConfig` of a scenario's plant half (and its run's seed and mode).

    The physics step is the scenario's ``physics_step_s`` shortened, if need be, to
    divide the controller's sampling period into whole sub-steps (20 ms -> 5 x 4 ms
    for the default 1/240 s), so that plant time and loop time never drift apart.
    """
    plant = scenario.plant
    return PlantConfig(
        robot=plant.robot,
        camera_preset=plant.camera,
        physics_step_s=physics_step_for(scenario.controller.period_s, plant.physics_step_s),
        noise_sigma_px=plant.noise.sigma_px,
        noise_clip_px=plant.noise.clip_px,
        seed=scenario.run.seed,
        render_mode=scenario.run.mode,
        render_robot=plant.render_robot,
        dynamics=plant.dynamics,
        target=target_path_from_spec(plant, base_dir),
    )


class SimDriver(Driver):
    """The in-process PyBullet plant.

    Args:
        plant_config: the plant; or give ``scenario`` (its plant half is used).
        scenario: a scenario; its run's ``time_mode`` and ``mode`` are used unless
            given explicitly.
        base_dir: folder for relative paths in the scenario (target files).
        hand_start_px: where the hand starts in the image, px (default: the
            scenario's, else the image centre).
        time_mode: ``"lockstep"`` or ``"realtime"``.
        clock: seconds from a monotonic clock (real-time mode), injectable.
        deliver_frames: rendered mode: also pass the frame in the observation.
        gui: open PyBullet's GUI instead of DIRECT (needs a display).
    """

    name = "sim"

    def __init__(
        self,
        plant_config: PlantConfig | None = None,
        *,
        scenario: Scenario | None = None,
        base_dir: Path | None = None,
        hand_start_px: tuple[float, float] | None = None,
        time_mode: str | None = None,
        clock: Callable[[], float] = time.monotonic,
        deliver_frames: bool = False,
        gui: bool = False,
    ) -> None:
        super().__init__()
        if plant_config is None:
            if scenario is None:
                raise ConfigError("the sim driver needs a plant_config or a scenario")
            plant_config = plant_config_from_scenario(scenario, base_dir)
        self.plant_config = plant_config
        if hand_start_px is None:
            hand_start_px = scenario.plant.hand_start_px if scenario is not None else (0.0, 0.0)
        self.hand_start_px = (float(hand_start_px[0]), float(hand_start_px[1]))
        mode = time_mode or (scenario.run.time_mode if scenario is not None else "lockstep")
        if mode not in ("lockstep", "realtime"):
            raise ConfigError(f"time_mode = {mode!r}: must be 'lockstep' or 'realtime'")
        self.time_mode = mode
        self._lockstep = mode == "lockstep"
        if gui:
            plant_config = dataclasses.replace(plant_config, gui=True)
            self.plant_config = plant_config
        self._clock = clock
        self._deliver_frames = deliver_frames
        self._plant: Plant | None = None
        self._held_mm_s: Vector3 = _ZERO3
        self._held_seq = -1
        self._applied_seq = -1
        self._applied_stamp_s = math.nan
        self._seq = -1
        self._status = RobotStatus.NONE
        self._t_activated = 0.0
        self._steps_done = 0

    @classmethod
    def from_spec(cls, spec: DriverSpec, **kwargs: Any) -> SimDriver:
        """``sim`` or ``sim?time_mode=realtime``."""
        if spec.host is not None or spec.path:
            raise ConfigError(f"driver URI {spec.uri!r}: sim takes no address")
        for key, value in spec.options.items():
            if key != "time_mode":
                raise ConfigError(f"driver URI {spec.uri!r}: unknown option {key!r}")
            kwargs["time_mode"] = value
        return cls(**kwargs)

    @property
    def lockstep(self) -> bool:
        """True in lockstep mode."""
        return self._lockstep

    @property
    def plant(self) -> Plant:
        """The plant (after ``configure``)."""
        if self._plant is None:
            raise ConfigError("the sim driver is not configured")
        return self._plant

    # -- hooks -------------------------------------------------------------------------
    def _configure(self) -> None:
        self._plant = Plant(self.plant_config)
        self._plant.reset_hand_px(self.hand_start_px)
        self._status = RobotStatus.POWERED

    def _activate(self) -> None:
        self._status = RobotStatus.POWERED | RobotStatus.ENABLED
        self._t_activated = self._clock()
        self._steps_done = 0

    def _deactivate(self) -> None:
        self._catch_up()
        self._held_mm_s = _ZERO3
        self._status = RobotStatus.POWERED

    def _close(self) -> None:
        if self._plant is not None:
            self._plant.close()
        self._status = RobotStatus.NONE

    def _apply(self, period_s: float) -> None:
        plant = self.plant
        if self._held_seq != self._applied_seq:
            self._applied_seq = self._held_seq
            self._applied_stamp_s = plant.time_s
        plant.apply_velocity3(self._held_mm_s, period_s)

    def _catch_up(self) -> None:
        """Real time: advance the plant by the physics steps elapsed on the wall clock."""
        if self._lockstep or self._plant is None or not self._status & RobotStatus.ENABLED:
            return
        step_s = self.plant_config.physics_step_s
        due = math.floor((self._clock() - self._t_activated) / step_s) - self._steps_done
        if due > 0:
            self._apply(due * step_s)
            self._steps_done += due

    def _advance(self, period_s: float) -> None:
        if self._lockstep:
            self._apply(period_s)

    def _write(self, cmd: Command) -> None:
        if not self._lockstep:
            self._catch_up()
        self._held_mm_s = cmd.velocity_mm_s
        self._held_seq = cmd.seq

    def _read(self) -> Observation:
        if not self._lockstep:
            self._catch_up()
        plant = self.plant
        self._seq += 1
        frame = None
        try:
            measured = plant.observe()
            hand_px: tuple[float, float] | None = measured.hand_px
            target_px: tuple[float, float] | None = measured.target_px
            hand_true = measured.hand_true_px
        except FeatureNotFoundError:
            hand_px = target_px = None
            hand_true = plant.camera.project_point_mm(plant.hand_point_mm())
        if self._deliver_frames and self.plant_config.render_mode == "rendered":
            frame = plant.render_frame()
        jac = plant.true_image_jacobian_rows()
        state = RobotState(
            hand_mm=plant.hand_point_mm(),
            joints_rad=plant.joint_position_tuple(),
            status=self._status,
            last_applied_seq=self._applied_seq,
            last_applied_stamp_s=self._applied_stamp_s,
        )
        truth = Truth(
            hand_px_true=hand_true,
            jacobian_px_per_mm=jac,
            applied_velocity_mm_s=plant.last_applied_velocity3,
            target_px_true=plant.target_point_px(),
        )
        return Observation(
            seq=self._seq,
            stamp_s=plant.time_s,
            hand_px=hand_px,
            target_px=target_px,
            frame=frame,
            robot_state=state,
            truth=truth,
        )
