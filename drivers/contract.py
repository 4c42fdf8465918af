"""The driver contract: checks every driver passes, as plain functions.

Like Gymnasium's ``check_env``, :func:`check_driver` takes a factory of fresh,
UNCONFIGURED drivers and raises :class:`AssertionError` naming the first rule
broken. Each check gets its own driver and closes it. Use it from any test::

    from drivers.contract import check_driver
    def test_sim_driver_meets_the_contract() -> None:
        check_driver(lambda: SimDriver(seed=0))

or parametrise over :data:`CHECKS` to see each rule as its own test.

A real-time driver (``driver.lockstep`` False) whose commands take a while to
show up passes ``reads_to_apply``: how many reads (each may block for the
next state) a command may take to appear as ``robot_state.last_applied_seq``.
The lockstep-only checks (plant time moves by exactly one period per
``advance``; ``deactivate`` stops motion within one period) are skipped for it.

To reach ERROR, a check makes one ``_read`` raise a LinkError (an attribute on
that instance, removed at once); the transport's other hooks run as usual.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from hil_bench.errors import LifecycleError, LimitError, LinkError
from hil_bench.types import RobotStatus

from .base import Driver
from .lifecycle import DriverState
from .types import Command, Observation, RobotState, Truth

__all__ = ["CHECKS", "ContractOptions", "assert_well_formed", "check_driver"]

DriverFactory = Callable[[], Driver]


@dataclass(frozen=True, slots=True)
class ContractOptions:
    """Knobs of the contract suite.

    Attributes:
        period_s: the period passed to ``advance``, s.
        reads_to_apply: reads allowed for a command to show as applied.
        velocity_mm_s: a small, safe test velocity, mm/s.
        stamp_tol_s: tolerance on lockstep plant time, s.
        position_tol_mm: how far a stopped hand may still move per period
            (physics round-off), mm.
    """

    period_s: float = 0.02
    reads_to_apply: int = 1
    velocity_mm_s: tuple[float, float, float] = (1.0, -1.0, 0.0)
    stamp_tol_s: float = 1e-9
    position_tol_mm: float = 1e-6


def _fail(rule: str, detail: str) -> AssertionError:
    return AssertionError(f"driver contract: {rule}: {detail}")


def _expect_refused(
    rule: str, error: type[Exception], call: Callable[[], object], driver: Driver
) -> None:
    try:
        call()
    except error:
        return
    except Exception as exc:
        raise _fail(rule, f"raised {type(exc).__name__} instead of {error.__name__}") from exc
    raise _fail(rule, f"accepted in state {driver.state.name}; expected {error.__name__}")


def _expect_state(rule: str, driver: Driver, state: DriverState) -> None:
    if driver.state is not state:
        raise _fail(rule, f"driver is {driver.state.name}, expected {state.name}")


def _enter_error(rule: str, d: Driver) -> None:
    """Make one ``_read`` of ``d`` raise a LinkError; ``d`` must then be in ERROR."""

    def fail() -> Observation:
        raise LinkError(f"{d.name}: the contract's injected link failure")

    vars(d)["_read"] = fail
    try:
        _expect_refused(f"{rule}: read whose hook raises", LinkError, d.read, d)
    finally:
        del vars(d)["_read"]
    _expect_state(rule, d, DriverState.ERROR)


def _finite_pair(value: object) -> bool:
    return (
        isinstance(value, tuple)
        and len(value) == 2
        and all(isinstance(v, float | int) and math.isfinite(v) for v in value)
    )


def _finite_vector(value: object, length: int | None) -> bool:
    return (
        isinstance(value, tuple)
        and (length is None or len(value) == length)
        and all(isinstance(v, float | int) and math.isfinite(v) for v in value)
    )


def assert_well_formed(obs: object) -> None:
    """Raise :class:`AssertionError` unless ``obs`` is a well-formed :class:`Observation`."""
    rule = "well-formed observation"
    if not isinstance(obs, Observation):
        raise _fail(rule, f"read() returned {type(obs).__name__}")
    if not isinstance(obs.seq, int) or obs.seq < 0:
        raise _fail(rule, f"seq {obs.seq!r} is not an int >= 0")
    if not math.isfinite(obs.stamp_s):
        raise _fail(rule, f"stamp_s {obs.stamp_s!r} not finite")
    for name in ("hand_px", "target_px"):
        value = getattr(obs, name)
        if value is not None and not _finite_pair(value):
            raise _fail(rule, f"{name} {value!r} is not 2 finite floats or None")
    frame = obs.frame
    if frame is not None and not (
        isinstance(frame, np.ndarray)
        and frame.dtype == np.uint8
        and frame.ndim == 3
        and frame.shape[2] == 3
    ):
        raise _fail(rule, "frame is not a uint8 (H, W, 3) array or None")
    if obs.hand_px is None and frame is None:
        raise _fail(rule, "neither hand_px nor a frame to detect it in")
    state = obs.robot_state
    if not isinstance(state, RobotState):
        raise _fail(rule, f"robot_state {state!r} is not a RobotState")
    if not _finite_vector(state.hand_mm, 3) or not _finite_vector(state.joints_rad, None):
        raise _fail(rule, "robot_state.hand_mm / joints_rad not finite tuples")
    if not isinstance(state.status, RobotStatus) or not isinstance(state.last_applied_seq, int):
        raise _fail(rule, "robot_state.status not a RobotStatus or last_applied_seq not int")
    truth = obs.truth
    if truth is not None and not (
        isinstance(truth, Truth)
        and _finite_pair(truth.hand_px_true)
        and len(truth.jacobian_px_per_mm) == 2
        and all(_finite_vector(row, 3) for row in truth.jacobian_px_per_mm)
        and _finite_vector(truth.applied_velocity_mm_s, 3)
    ):
        raise _fail(rule, f"truth {truth!r} is malformed")


def check_lifecycle_refusals(make: DriverFactory, opt: ContractOptions) -> None:
    """Commands are refused before activate, after deactivate and after close."""
    rule = "lifecycle"
    d = make()
    try:
        _expect_state(rule, d, DriverState.UNCONFIGURED)
        cmd = Command(0, opt.velocity_mm_s, 0.0)
        _expect_refused("write before configure", LifecycleError, lambda: d.write(cmd), d)
        _expect_refused("read before configure", LifecycleError, d.read, d)
        _expect_refused("activate before configure", LifecycleError, d.activate, d)
        d.configure()
        _expect_state(rule, d, DriverState.INACTIVE)
        _expect_refused("configure twice", LifecycleError, d.configure, d)
        assert_well_formed(d.read())
        _expect_refused("write while INACTIVE", LifecycleError, lambda: d.write(cmd), d)
        d.activate()
        _expect_state(rule, d, DriverState.ACTIVE)
        d.write(cmd)
        d.deactivate()
        _expect_state(rule, d, DriverState.INACTIVE)
        cmd1 = Command(1, opt.velocity_mm_s, 0.0)
        _expect_refused("write after deactivate", LifecycleError, lambda: d.write(cmd1), d)
        assert_well_formed(d.read())
        d.close()
        _expect_state(rule, d, DriverState.CLOSED)
        _expect_refused("write after close", LifecycleError, lambda: d.write(cmd1), d)
        _expect_refused("read after close", LifecycleError, d.read, d)
        _expect_refused("activate after close", LifecycleError, d.activate, d)
        d.close()  # twice is fine
    finally:
        d.close()


def check_close_from_any_state(make: DriverFactory, opt: ContractOptions) -> None:
    """``close()`` works from UNCONFIGURED, INACTIVE, ACTIVE and ERROR, and twice."""
    for steps in (0, 1, 2, 3):
        d = make()
        if steps >= 1:
            d.configure()
        if steps >= 2:
            d.activate()
            d.write(Command(0, opt.velocity_mm_s, 0.0))
        if steps >= 3:
            _enter_error("close from ERROR", d)
        d.close()
        d.close()
        _expect_state("close", d, DriverState.CLOSED)


def check_context_manager(make: DriverFactory, opt: ContractOptions) -> None:
    """``with driver:`` configures and activates, and closes on exit and on error."""
    d = make()
    with d as entered:
        if entered is not d or d.state is not DriverState.ACTIVE:
            raise _fail("context manager", f"inside `with` the driver is {d.state.name}")
        d.write(Command(0, opt.velocity_mm_s, 0.0))
    _expect_state("context manager", d, DriverState.CLOSED)
    d = make()
    try:
        with d:
            raise KeyError("boom")
    except KeyError:
        pass
    if d.state is not DriverState.CLOSED:
        raise _fail("context manager", "an exception inside `with` left the driver open")


def check_error_state(make: DriverFactory, opt: ContractOptions) -> None:
    """A hook that raises leaves ERROR, where calls are refused; ``deactivate()`` recovers."""
    rule = "error state"
    with make() as d:
        d.write(Command(0, opt.velocity_mm_s, 0.0))
        _enter_error(rule, d)
        cmd = Command(1, opt.velocity_mm_s, 0.0)
        _expect_refused("write in ERROR", LifecycleError, lambda: d.write(cmd), d)
        _expect_refused("read in ERROR", LifecycleError, d.read, d)
        _expect_refused("advance in ERROR", LifecycleError, partial(d.advance, opt.period_s), d)
        _expect_refused("activate in ERROR", LifecycleError, d.activate, d)
        d.deactivate()  # the transport's own _deactivate, after a failed read
        _expect_state(rule, d, DriverState.INACTIVE)
        assert_well_formed(d.read())
        d.activate()
        d.write(cmd)
        _expect_state(rule, d, DriverState.ACTIVE)


def check_reads(make: DriverFactory, opt: ContractOptions) -> None:
    """Reads are well formed; ``seq`` increases; stamps never go back."""
    rule = "reads"
    with make() as d:
        last: Observation | None = None
        for i in range(6):
            obs = d.read()
            assert_well_formed(obs)
            if last is not None:
                if obs.seq <= last.seq:
                    raise _fail(rule, f"seq {obs.seq} after {last.seq}")
                if obs.stamp_s < last.stamp_s:
                    raise _fail(rule, f"stamp {obs.stamp_s} s after {last.stamp_s} s")
                expected_s = opt.period_s if i % 2 == 0 else 0.0
                step_s = obs.stamp_s - last.stamp_s
                if d.lockstep and abs(step_s - expected_s) > opt.stamp_tol_s:
                    raise _fail(rule, f"lockstep plant time moved {step_s} s, not {expected_s} s")
            last = obs
            if i % 2 == 1:
                d.advance(opt.period_s)
        stats = d.stats
        if stats.reads != 6 or stats.advances != 3:
            raise _fail(rule, f"stats {stats} do not count 6 reads and 3 advances")


def check_command_applied(make: DriverFactory, opt: ContractOptions) -> None:
    """A written command's ``seq`` shows as ``last_applied_seq`` after one advance."""
    rule = "command applied"
    with make() as d:
        before = d.read().robot_state
        if before is None or before.last_applied_seq >= 7:
            raise _fail(rule, f"before any command last_applied_seq is {before!r}")
        for seq in (7, 8):
            d.write(Command(seq, opt.velocity_mm_s, 0.0))
            d.advance(opt.period_s)
            applied = -1
            for _ in range(opt.reads_to_apply):
                state = d.read().robot_state
                applied = state.last_applied_seq if state is not None else -1
                if applied == seq:
                    break
            if applied != seq:
                raise _fail(rule, f"wrote seq {seq}, robot_state says {applied}")
        if d.last_command_seq != 8 or d.stats.writes != 2:
            raise _fail(rule, f"last_command_seq {d.last_command_seq}, stats {d.stats}")


def check_bad_commands_refused(make: DriverFactory, opt: ContractOptions) -> None:
    """NaN/Inf velocity and non-increasing ``seq`` raise LimitError; the driver stays usable."""
    with make() as d:
        d.write(Command(5, opt.velocity_mm_s, 0.0))
        bad = [
            Command(6, (math.nan, 0.0, 0.0), 0.0),
            Command(6, (0.0, math.inf, 0.0), 0.0),
            Command(6, (0.0, 0.0, -math.inf), 0.0),
            Command(5, opt.velocity_mm_s, 0.0),
            Command(4, opt.velocity_mm_s, 0.0),
        ]
        for cmd in bad:
            _expect_refused(f"command {cmd}", LimitError, partial(d.write, cmd), d)
        if d.state is not DriverState.ACTIVE or d.last_command_seq != 5:
            raise _fail("bad commands", f"state {d.state.name}, last seq {d.last_command_seq}")
        if d.stats.refused < len(bad) or d.stats.writes != 1:
            raise _fail("bad commands", f"stats {d.stats} do not count the refusals")
        d.write(Command(6, opt.velocity_mm_s, 0.0))


def check_deactivate_stops(make: DriverFactory, opt: ContractOptions) -> None:
    """Lockstep: after ``deactivate`` the hand stops within one period."""
    d = make()
    if not d.lockstep:
        d.close()
        return
    with d:
        d.write(Command(0, opt.velocity_mm_s, 0.0))
        d.advance(opt.period_s)
        d.deactivate()
        d.advance(opt.period_s)
        first = d.read().robot_state
        d.advance(opt.period_s)
        second = d.read().robot_state
        if first is None or second is None:
            raise _fail("deactivate stops", "no robot_state to check")
        moved_mm = max(abs(a - b) for a, b in zip(first.hand_mm, second.hand_mm, strict=True))
        if moved_mm > opt.position_tol_mm:
            raise _fail("deactivate stops", f"the hand moved {moved_mm} mm after deactivate")


CHECKS: tuple[Callable[[DriverFactory, ContractOptions], None], ...] = (
    check_lifecycle_refusals,
    check_close_from_any_state,
    check_error_state,
    check_context_manager,
    check_reads,
    check_command_applied,
    check_bad_commands_refused,
    check_deactivate_stops,
)
"""Every contract check, in order; each takes ``(factory, options)``."""


def check_driver(make_driver: DriverFactory, options: ContractOptions | None = None) -> None:
    """Run every check of :data:`CHECKS` on fresh drivers from ``make_driver``.

    Raises:
        AssertionError: naming the first rule a driver breaks.
    """
    opt = options or ContractOptions()
    for check in CHECKS:
        check(make_driver, opt)
