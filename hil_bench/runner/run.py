"""A whole run of a scenario: driver, fixed-period loop, run log, summary, figures.

:func:`run_scenario` is what ``hil-bench run`` calls. Everything that can be
refused — parameters, pairing, the driver and its plant — is built and
configured before anything is written, so a bad scenario leaves no files. The
log is then written row by row as the loop goes (``run.csv``, flushed per row),
so a run interrupted by Ctrl-C or by an exception keeps every sample taken so
far, and the summary and figures are still made from it before the error is
re-raised. ``meta.json`` (scenario, seed, modes, versions) is written before the
first tick and completed with the summary (in its ``summary`` key) at the end.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivers.base import Driver
from drivers.camera.feed import (
    ANALYTIC_PROJECTION,
    CAMERA_MODES,
    FRAME_MODES,
    IN_PROCESS_RENDER,
)
from drivers.registry import Registry
from drivers.types import Observation
from hil_bench.adrc import AxisParams, ControllerParams, load_presets
from hil_bench.clock import MonotonicClock
from hil_bench.controllers.adrc_law import AdrcLaw
from hil_bench.controllers.kinds import build_law
from hil_bench.controllers.pairing import AxisPairing, default_pairing
from hil_bench.controllers.probe import DirectionProbe
from hil_bench.errors import ConfigError, LinkError, ScenarioError
from hil_bench.plant.noise import ImageNoise
from hil_bench.runner.controller import EyeHandController, ProbeUse
from hil_bench.runner.detection import FrameDetector
from hil_bench.runner.drivers import build_driver
from hil_bench.runner.markers import marker_features
from hil_bench.runner.outdir import claim_run_dir, new_run_dir
from hil_bench.runner.result import RUN_END_COLUMNS, RunResult, finish_run, run_end_columns
from hil_bench.runner.rows import RowBuilder, joint_columns, run_log_columns
from hil_bench.runner.supervisor import Supervisor, link_stop, stop_robot
from hil_bench.runtime.loop import (
    FixedPeriodLoop,
    LoopResult,
    RunStopped,
    StopReason,
    Tick,
    TickOutcome,
)
from hil_bench.runtime.timing import TimeMode
from hil_bench.scenarios.schema import Scenario
from hil_bench.scheduling import SchedulingRequest, scheduled
from hil_bench.telemetry import (
    RUN_LOG_FILENAME,
    RunLogWriter,
    collect_versions,
    write_run_meta,
)
from hil_bench.telemetry.kept_columns import KeptColumns
from hil_bench.vision.camera import PRESETS as CAMERA_PRESETS
from robots import described_robot

if TYPE_CHECKING:
    from hil_bench.runner.recording import RunRecorder


def controller_params(scenario: Scenario, base_dir: Path | None = None) -> ControllerParams:
    """The scenario's ADRC parameters: its preset, inline axis overrides, saturation."""
    spec = scenario.controller
    presets_file = spec.presets_file
    if presets_file is not None and base_dir is not None:
        presets_file = str((base_dir / presets_file).resolve())
    params = load_presets(presets_file).controller(spec.preset)
    x, y = params.x, params.y
    if spec.x:
        x = AxisParams.from_mapping({**x.to_dict(), **spec.x}, "controller.x")
    if spec.y:
        y = AxisParams.from_mapping({**y.to_dict(), **spec.y}, "controller.y")
    if spec.u_max_mm_s is not None:
        x, y = x.replace(u_max_mm_s=spec.u_max_mm_s), y.replace(u_max_mm_s=spec.u_max_mm_s)
    return ControllerParams(x=x, y=y, name=params.name)


LOCKSTEP_FLUSH_S = 0.1
"""The most wall time, s, of a lockstep run's log rows that a kill can lose (the
writer hands rows to the OS together; docs/telemetry.md)."""


def scenario_pairing(scenario: Scenario) -> AxisPairing:
    """The scenario's pairing, or the camera preset's default."""
    pairing = scenario.controller.pairing
    if pairing == "probe":
        raise ScenarioError('controller.pairing = "probe": found by the run\'s probe, not here')
    if pairing == "preset":
        camera = scenario.plant.camera
        if not isinstance(camera, str):
            raise ScenarioError(
                'controller.pairing = "preset": the preset pairings are worked out for each '
                "camera preset, and plant.camera is a table (its own pose): give "
                'controller.pairing = "probe" or { x = "+x", y = "+y" } (docs/camera.md)'
            )
        if camera not in CAMERA_PRESETS:
            raise ScenarioError(
                f"plant.camera: unknown camera preset {camera!r}; "
                f"known: {', '.join(sorted(CAMERA_PRESETS))}"
            )
        return default_pairing(camera)
    return AxisPairing.from_names(pairing.x, pairing.y)


def _threshold_stop(threshold_px: float) -> Callable[[Observation, Tick], bool]:
    def stop(obs: Observation, tick: Tick) -> bool:
        hand, target = obs.hand_px, obs.target_px
        if hand is None or target is None:
            return False
        return math.hypot(hand[0] - target[0], hand[1] - target[1]) < threshold_px

    return stop


def run_scenario(
    scenario: Scenario,
    out_dir: str | Path | None,
    *,
    new_folder_in: str | Path | None = None,
    base_dir: Path | None = None,
    figures: bool = True,
    progress: bool = False,
    driver_options: dict[str, Any] | None = None,
    registry: Registry | None = None,
    recorder: RunRecorder | None = None,
) -> RunResult:
    """Run ``scenario``; write ``run.csv``, ``meta.json`` (with the summary) and the figures.

    Args:
        scenario: the validated scenario (its ``run.driver`` names the driver).
        out_dir: the run's output folder (created once the driver is configured; refused
            if it holds a run already).
        new_folder_in: instead of ``out_dir``, a new ``YYYYmmdd-HHMMSS`` folder made
            exclusively in this one (``hil-bench run``'s default).
        base_dir: folder that relative paths in the scenario are relative to.
        figures: write the PNG figures.
        progress: show a progress bar (tqdm, on stderr).
        driver_options: the caller's options for the driver (``{"gui": True}``).
        registry: where ``run.driver`` is looked up (default: shipped drivers and plug-ins).
        recorder: takes every tick and its log row off the loop (a rerun recording, saved
            frames; :mod:`hil_bench.runner.recording`); the caller closes it.
    """
    run = scenario.run
    params = controller_params(scenario, base_dir)
    spec = scenario.controller
    probe = None
    if spec.probes:
        probe = ProbeUse(
            DirectionProbe(spec.period_s, spec.probe_plan),
            mode="decouple" if spec.decouple == "probe" else "pairing",
        )
    law = build_law(
        spec.kind,
        spec.period_s,
        adrc=params,
        params=None if spec.kind == "adrc" else spec.baseline_params(),
        j_hat_from_probe=spec.j_hat == "probe",
    )
    controller = EyeHandController(
        law,
        spec.period_s,
        None if probe is not None else scenario_pairing(scenario),
        spec.stale_policy,
        probe=probe,
    )
    driver = build_driver(scenario, base_dir, driver_options, registry=registry)
    try:
        driver.configure()
    except BaseException:
        driver.close()
        raise
    mode = (
        TimeMode.REALTIME
        if run.time_mode == "realtime" or not driver.lockstep
        else TimeMode.LOCKSTEP
    )
    realtime = run.realtime
    request = SchedulingRequest(realtime.fifo_priority, realtime.cpus, realtime.timerslack_ns)
    try:
        if mode is TimeMode.REALTIME:
            with scheduled(request):  # refused here, in one line, before a folder is made
                pass
        if new_folder_in is not None:
            out = new_run_dir(new_folder_in)
        elif out_dir is not None:
            out = claim_run_dir(out_dir)
        else:
            raise ConfigError("run_scenario: give out_dir or new_folder_in")
        recording = (
            None if recorder is None else recorder.open(out, lockstep=mode is TimeMode.LOCKSTEP)
        )
    except BaseException:
        driver.close()
        raise
    meta: dict[str, Any] = {
        "scenario": scenario.model_dump(mode="json"),
        **({"controller_params": params.to_dict()} if spec.kind == "adrc" else {}),
        "controller": law.describe(),
        "pairing": "probe" if controller.probing else list(controller.pairing.names()),
        "observation_mode": run.mode,
        "camera_mode": _camera_mode(driver, run.mode),
        "time_mode": mode.value,
        "driver": run.driver,
        "seed": run.seed,
        "versions": collect_versions(),
        "started_unix_s": time.time(),
    }
    if recording is not None:
        meta["recording"] = recording
    write_run_meta(out, meta)
    log_path = out / RUN_LOG_FILENAME
    approach_start = spec.probe_ticks
    duration_s = run.duration_s + scenario.approach_start_s  # the probe counts in the run
    total_ticks = round(duration_s / spec.period_s)
    bar = _progress_bar(total_ticks, scenario.name) if progress else None
    robot_joints = _robot_joint_columns(scenario)
    rows = RowBuilder(
        controller,
        driver,
        approach_start=approach_start,
        period_s=spec.period_s,
        joint_columns=robot_joints,
    )
    loop_result: LoopResult | None = None
    stop: RunStopped | None = None
    reason = "error"
    started = time.perf_counter()
    # lockstep: rows go to the OS together, at least every LOCKSTEP_FLUSH_S of wall
    # time (the writer's flusher thread) and at the end; real time: each row at once
    flush_s = LOCKSTEP_FLUSH_S if mode is TimeMode.LOCKSTEP else 0.0
    # lockstep: what the run's end reads is kept as it is written, not read back from the
    # log (6 % of a tick); real time: read back at the end, because keeping packs its
    # rows every 256 ticks, 0.3-0.6 ms inside one tick, where a real-time loop waits anyway;
    # the columns only the figures read are kept as float32 (4 bytes a cell, not 8)
    kept_names = run_end_columns(figures)
    figure_only = kept_names - RUN_END_COLUMNS
    kept = KeptColumns(kept_names, single=figure_only) if mode is TimeMode.LOCKSTEP else None
    with RunLogWriter(log_path, run_log_columns(robot_joints), flush_interval_s=flush_s) as writer:

        def on_tick(outcome: TickOutcome) -> None:
            row = rows.row(outcome)
            writer.write(row)
            if kept is not None:
                kept.add(row)
            if recorder is not None:
                recorder.tick(outcome, row)
            if bar is not None:
                bar.update(1)

        supervisor = Supervisor(
            scenario.supervise,
            controller,
            scenario.controller.period_s,
            realtime=mode is TimeMode.REALTIME,
            threshold_stop=_threshold_stop(run.threshold_px) if run.stop_on_threshold else None,
        )
        clock = MonotonicClock(spin_s=realtime.spin_s)
        # built before the driver enables the robot: from then on its watchdog counts
        # (a first numpy generator alone takes ~14 ms here); so is OpenCV loaded, where
        # frames are drawn, sent or captured (70 ms: an analytic run never loads it)
        detect = frame_detector(scenario, meta["camera_mode"])
        if meta["camera_mode"] in FRAME_MODES:
            importlib.import_module("cv2")
        try:
            with driver:
                loop = FixedPeriodLoop(
                    driver,
                    supervisor.control,
                    period_s=scenario.controller.period_s,
                    mode=mode,
                    clock=clock,
                    detect=detect,
                    stop=supervisor.stop,
                    on_tick=on_tick,
                    duration_s=duration_s,
                    keep_stamps=False,  # (its rows log the period and four stages' durations)
                )
                if recorder is not None:  # (frames asked for the recording stay off the loop)
                    loop.detect = recorder.detect_stage(loop.detect)
                try:
                    if mode is TimeMode.REALTIME:
                        with scheduled(request) as holding:
                            meta["realtime"] = {"scheduling": holding}
                            loop_result = loop.run()
                    else:
                        loop_result = loop.run()
                except LinkError as exc:  # the plant went silent or away: the run stops
                    stopped: RunStopped | None = link_stop(exc)
                else:
                    stopped = loop_result.stopped
                if stopped is not None:
                    stop = stopped
                    reason = StopReason.SUPERVISOR.value
                    if recorder is not None:  # logged now, not after the figures
                        recorder.stopped(stop.reason, stop.message)
                    failed = stop_robot(driver, len(loop.record) * scenario.controller.period_s)
                    if failed:  # the link or the robot is what failed: say so, go on
                        meta["stop_errors"] = failed
                elif loop_result is not None:
                    reason = loop_result.reason.value
        finally:
            if bar is not None:
                bar.close()
            wall_s = time.perf_counter() - started
            writer.close()
            meta["counts"] = _counts(driver, controller, rows)
            if "realtime" in meta:  # what the waits cost and how late the sleeps woke
                meta["counts"]["waits"] = clock.wait_stats().to_dict()
            if probe is not None:
                meta["probe"] = _probe_meta(controller)
            if stop is not None:
                meta["supervisor"] = {"reason": stop.reason, "message": stop.message}
            # (a row written but not kept, by an interrupt between the two, or a cell
            # that is no number: the log is read back)
            columns = None
            if kept is not None and kept.intact and len(kept) == writer.rows_written:
                columns = kept.columns()
            try:  # (the recording's last ticks and its flush start; the run's end runs anyway)
                if recorder is not None:
                    recorder.loop_ended()
            finally:
                result = finish_run(out, log_path, scenario, meta, reason, wall_s, figures, columns)
            result.loop = loop_result
            result.stop = stop
            result.counts = meta["counts"]
    return result


def _probe_meta(controller: EyeHandController) -> dict[str, Any]:
    """What the probe measured and chose, for meta.json (its ticks are in run.csv)."""
    result = controller.probe_result
    law = controller.law
    if result is None:
        return {"finished": False}
    pairing = controller.pairing
    chosen: dict[str, Any] = {"map": list(pairing.names())}
    if isinstance(pairing, AxisPairing):
        chosen["coupling"] = result.coupling(pairing)
    else:
        chosen["matrix"] = pairing.matrix.tolist()
        chosen["gain_px_per_mm"] = pairing.gain
    return {
        "finished": True,
        "ticks": result.ticks,
        "step_mm": result.step_mm,
        "axes": list(result.axes),
        "response_px_per_mm": [list(row) for row in result.response_px_per_mm],
        "noise_px": result.noise_px,
        **({"j_hat": list(law.j_hat)} if isinstance(law, AdrcLaw) else {}),
        **chosen,
    }


def frame_detector(scenario: Scenario, camera_mode: str) -> FrameDetector:
    """The loop's detect stage for ``scenario``: its markers, and its seeded image noise
    on the hand (the sequence the in-process plant draws for the hand it finds itself)
    unless the frames come from a real camera (``?camera=video``), which brings its own
    (the scenario's noise models the simulated camera)."""
    noise = scenario.plant.noise
    real = camera_mode == CAMERA_MODES["video"]
    seeded = None if real else ImageNoise(noise.sigma_px, noise.clip_px, scenario.run.seed)
    return FrameDetector(*marker_features(scenario), noise=seeded)


def _camera_mode(driver: Driver, observation_mode: str) -> str:
    """How the run saw: the driver's ``camera_mode`` (a wrapper forwards the inner one's),
    else the scenario's observation mode."""
    mode = driver.camera_mode
    if mode is not None:
        return mode
    return IN_PROCESS_RENDER if observation_mode == "rendered" else ANALYTIC_PROJECTION


def _robot_joint_columns(scenario: Scenario) -> tuple[str, ...]:
    """The log's joint columns of the scenario's robot; none for a robot this bench has
    no description of (a real cell's arm behind a socket or CAN driver: it may still
    report its joints, which are then not logged)."""
    robot = described_robot(scenario.plant.robot)
    return () if robot is None else joint_columns(robot)


def _counts(driver: Driver, controller: EyeHandController, rows: RowBuilder) -> dict[str, Any]:
    """What was injected and what the run saw, for meta.json and the timing report."""
    stats = driver.stats
    counts: dict[str, Any] = {
        "observations": stats.reads,
        "stale_observations": stats.stale,
        "held_ticks": controller.held_ticks,
        "commands_sent": rows.sent_commands,
        "lost_commands": rows.lost_commands,
    }
    if driver.unwrapped is not driver:  # faults were injected: what each wrapper did
        counts["injected"] = driver.injected_counts()
    return counts


def _progress_bar(total: int, name: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="sample", leave=False, mininterval=0.5)


__all__ = [
    "RunResult",
    "StopReason",
    "controller_params",
    "run_scenario",
    "scenario_pairing",
]
