"""The driver base owns the rules: the lifecycle (and ERROR), message checks, counters."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.base import Driver
from drivers.context import DriverContext
from drivers.lifecycle import DriverState
from drivers.types import Command, Observation, RobotState
from drivers.uri import UriForm, parse_uri
from hil_bench.errors import ConfigError, LifecycleError, LimitError, LinkError, StaleDataError
from hil_bench.types import RobotStatus


class RecordingDriver(Driver):
    """Records hook calls; hooks named in ``fail`` raise ``raises`` (``OSError``)."""

    name = "recording"

    def __init__(
        self, fail: frozenset[str] = frozenset(), raises: type[BaseException] = OSError
    ) -> None:
        super().__init__()
        self.calls: list[str] = []
        self.fail = fail
        self.raises = raises
        self.seq = -1
        self.stamp_s = 0.0
        self.written: list[Command] = []

    def _hook(self, name: str) -> None:
        self.calls.append(name)
        if name in self.fail:
            raise self.raises(f"{name} failed")

    def _configure(self) -> None:
        self._hook("configure")

    def _activate(self) -> None:
        self._hook("activate")

    def _deactivate(self) -> None:
        self._hook("deactivate")

    def _close(self) -> None:
        self._hook("close")

    def _advance(self, period_s: float) -> None:
        self._hook("advance")
        self.stamp_s += period_s

    def _read(self) -> Observation:
        self._hook("read")
        self.seq += 1
        state = RobotState((0.0, 0.0, 0.0), (), RobotStatus.POWERED, -1, math.nan)
        return Observation(self.seq, self.stamp_s, (0.0, 0.0), (1.0, 1.0), robot_state=state)

    def _write(self, cmd: Command) -> None:
        self._hook("write")
        self.written.append(cmd)


def _in_state(state: DriverState) -> RecordingDriver:
    d = RecordingDriver()
    if state is DriverState.CLOSED:
        d.close()
        return d
    if state is not DriverState.UNCONFIGURED:
        d.configure()
    if state is DriverState.ACTIVE:
        d.activate()
    return d


def _cmd(seq: int, v: tuple[float, float, float] = (1.0, 2.0, 3.0)) -> Command:
    return Command(seq, v, 0.0)


def test_lifecycle_runs_hooks_in_order() -> None:
    d = RecordingDriver()
    states = [d.state]
    for step in (d.configure, d.activate, d.deactivate, d.close):
        step()
        states.append(d.state)
    assert states == [
        DriverState.UNCONFIGURED,
        DriverState.INACTIVE,
        DriverState.ACTIVE,
        DriverState.INACTIVE,
        DriverState.CLOSED,
    ]
    assert d.calls == ["configure", "activate", "deactivate", "close"]


@pytest.mark.parametrize(
    "state", [DriverState.UNCONFIGURED, DriverState.INACTIVE, DriverState.CLOSED]
)
def test_write_is_refused_unless_active(state: DriverState) -> None:
    d = _in_state(state)
    with pytest.raises(LifecycleError, match="write"):
        d.write(_cmd(0))
    assert "write" not in d.calls
    assert d.stats.refused == 1


@pytest.mark.parametrize("state", [DriverState.UNCONFIGURED, DriverState.CLOSED])
def test_read_and_advance_are_refused_without_a_link(state: DriverState) -> None:
    d = _in_state(state)
    with pytest.raises(LifecycleError):
        d.read()
    with pytest.raises(LifecycleError):
        d.advance(0.02)


@pytest.mark.parametrize("state", [DriverState.INACTIVE, DriverState.ACTIVE])
def test_read_is_allowed_when_inactive_or_active(state: DriverState) -> None:
    d = _in_state(state)
    assert d.read().seq == 0
    assert d.stats.reads == 1


def test_transitions_from_the_wrong_state_are_errors_not_no_ops() -> None:
    d = RecordingDriver()
    with pytest.raises(LifecycleError, match="activate"):
        d.activate()
    with pytest.raises(LifecycleError, match="deactivate"):
        d.deactivate()
    d.configure()
    with pytest.raises(LifecycleError, match="configure"):
        d.configure()
    d.close()
    with pytest.raises(LifecycleError):
        d.configure()
    assert isinstance(LifecycleError("x"), RuntimeError)


def test_close_deactivates_first_and_is_idempotent() -> None:
    d = _in_state(DriverState.ACTIVE)
    d.close()
    d.close()
    assert d.calls == ["configure", "activate", "deactivate", "close"]
    assert d.state is DriverState.CLOSED


def test_close_of_an_unconfigured_driver_runs_no_hook() -> None:
    d = RecordingDriver()
    d.close()
    assert d.calls == []
    assert d.state is DriverState.CLOSED


def test_close_still_closes_when_deactivate_fails() -> None:
    d = RecordingDriver(fail=frozenset({"deactivate"}))
    d.configure()
    d.activate()
    with pytest.raises(OSError, match="deactivate failed"):
        d.close()
    assert d.state is DriverState.CLOSED
    assert d.calls[-1] == "close"
    assert d.stats.errors == 1


def test_a_failed_deactivate_leaves_the_driver_in_error_never_active() -> None:
    d = RecordingDriver(fail=frozenset({"deactivate"}))
    d.configure()
    d.activate()
    with pytest.raises(OSError, match="deactivate failed"):
        d.deactivate()
    assert d.state is DriverState.ERROR
    with pytest.raises(LifecycleError, match="driver is ERROR"):
        d.write(_cmd(0))


def _failing_in(hook: str, error: type[BaseException] = LinkError) -> RecordingDriver:
    """A driver whose ``hook`` raised ``error`` once, from the state that allows it."""
    d = RecordingDriver(fail=frozenset({hook}), raises=error)
    steps: dict[str, list[Callable[[], object]]] = {
        "configure": [d.configure],
        "activate": [d.configure, d.activate],
        "read": [d.configure, d.read],
        "write": [d.configure, d.activate, lambda: d.write(_cmd(0))],
        "advance": [d.configure, d.activate, lambda: d.advance(0.02)],
    }
    calls = steps[hook]
    for call in calls[:-1]:
        call()
    with pytest.raises(error, match=f"{hook} failed"):
        calls[-1]()
    d.fail = frozenset()  # the hooks work again (a reconnected link, a restarted server)
    return d


@pytest.mark.parametrize("hook", ["configure", "activate", "read", "write", "advance"])
def test_a_hook_that_raises_leaves_the_driver_in_error(hook: str) -> None:
    d = _failing_in(hook)
    assert d.state is DriverState.ERROR
    assert isinstance(d.error, LinkError)
    assert d.stats.errors == 1
    assert d.stats.refused == 0
    assert repr(d) == "<RecordingDriver 'recording' error>"


@pytest.mark.parametrize("hook", ["configure", "activate", "read", "write", "advance"])
def test_in_error_read_write_advance_and_activate_are_refused_naming_the_state(
    hook: str,
) -> None:
    d = _failing_in(hook)
    calls_before = list(d.calls)
    for name, call in (
        ("read", d.read),
        ("write", lambda: d.write(_cmd(1))),
        ("advance", lambda: d.advance(0.02)),
        ("activate", d.activate),
        ("configure", d.configure),
    ):
        with pytest.raises(LifecycleError, match=rf"{name}\(\).*driver is ERROR \(LinkError: "):
            call()
    assert d.calls == calls_before  # no hook ran
    assert d.stats.refused == 5
    assert d.state is DriverState.ERROR


@pytest.mark.parametrize("hook", ["activate", "read", "write", "advance"])
def test_deactivate_from_error_stops_the_robot_and_recovers_to_inactive(hook: str) -> None:
    d = _failing_in(hook)
    d.deactivate()
    assert d.calls[-1] == "deactivate"
    assert d.state is DriverState.INACTIVE
    assert d.error is None
    d.activate()  # usable again
    d.write(_cmd(5))
    assert d.last_command_seq == 5


def test_a_deactivate_from_error_that_fails_again_stays_in_error() -> None:
    d = _failing_in("read")
    d.fail = frozenset({"deactivate"})
    with pytest.raises(LinkError, match="deactivate failed"):
        d.deactivate()
    assert d.state is DriverState.ERROR
    assert str(d.error) == "deactivate failed"  # the newest cause


def test_after_a_failed_configure_only_close_is_left_and_it_runs_no_hook() -> None:
    d = _failing_in("configure")
    with pytest.raises(LifecycleError, match="failed configure"):
        d.deactivate()
    d.close()
    assert d.state is DriverState.CLOSED
    assert d.calls == ["configure"]


@pytest.mark.parametrize("hook", ["activate", "read", "write", "advance"])
def test_close_from_error_deactivates_then_closes(hook: str) -> None:
    d = _failing_in(hook)
    d.close()
    assert d.state is DriverState.CLOSED
    assert d.calls[-2:] == ["deactivate", "close"]
    assert d.error is None


def test_close_from_error_reraises_a_failed_deactivate_after_closing() -> None:
    d = _failing_in("read")
    d.fail = frozenset({"deactivate"})
    with pytest.raises(LinkError, match="deactivate failed"):
        d.close()
    assert d.state is DriverState.CLOSED
    assert d.calls[-2:] == ["deactivate", "close"]
    d.close()  # twice is fine


def test_a_command_the_plant_refuses_for_its_value_leaves_the_driver_active() -> None:
    d = _failing_in("write", error=LimitError)
    assert d.state is DriverState.ACTIVE
    assert d.error is None
    assert d.stats.errors == 1
    assert d.last_command_seq == -1  # not accepted
    d.write(_cmd(0))  # the same seq again: the refused one was never accepted
    assert d.stats.writes == 1


@pytest.mark.parametrize("hook", ["read", "advance"])
def test_a_limit_error_out_of_another_hook_is_an_error(hook: str) -> None:
    d = _failing_in(hook, error=LimitError)
    assert d.state is DriverState.ERROR


def test_the_bases_own_refusals_do_not_enter_error() -> None:
    d = _in_state(DriverState.ACTIVE)
    d.write(_cmd(3))
    for bad in (_cmd(3), _cmd(4, (math.nan, 0.0, 0.0)), Command(4, (0.0, 0.0, 0.0), math.inf)):
        with pytest.raises(LimitError):
            d.write(bad)
    with pytest.raises(ConfigError):
        d.advance(0.0)
    d.stamp_s = math.nan
    with pytest.raises(StaleDataError):
        d.read()
    with pytest.raises(LifecycleError):
        d.configure()
    assert d.state is DriverState.ACTIVE
    assert (d.stats.refused, d.stats.errors) == (6, 0)


def test_a_keyboard_interrupt_inside_a_hook_also_enters_error() -> None:
    d = _failing_in("read", error=KeyboardInterrupt)
    assert d.state is DriverState.ERROR


def test_context_manager_closes_a_driver_whose_activate_failed() -> None:
    d = RecordingDriver(fail=frozenset({"activate"}), raises=LinkError)
    with pytest.raises(LinkError, match="activate failed"), d:
        pass
    assert d.state is DriverState.CLOSED
    assert d.calls == ["configure", "activate", "deactivate", "close"]


def test_context_manager_on_a_failed_configure_closes_without_hooks() -> None:
    d = RecordingDriver(fail=frozenset({"configure"}), raises=LinkError)
    with pytest.raises(LinkError, match="configure failed"), d:
        pass
    assert d.state is DriverState.CLOSED
    assert d.calls == ["configure"]


def test_context_manager_configures_activates_and_closes() -> None:
    d = RecordingDriver()
    with d as entered:
        assert entered is d
        inside = d.state
        d.write(_cmd(0))
    assert (inside, d.state) == (DriverState.ACTIVE, DriverState.CLOSED)
    assert d.calls == ["configure", "activate", "write", "deactivate", "close"]


def test_context_manager_closes_on_error_and_refuses_a_closed_driver() -> None:
    d = RecordingDriver()
    with pytest.raises(KeyError), d:
        raise KeyError("boom")
    assert d.state is DriverState.CLOSED
    with pytest.raises(LifecycleError), d:
        pass


def test_context_manager_on_an_inactive_driver_only_activates() -> None:
    d = _in_state(DriverState.INACTIVE)
    with d:
        pass
    assert d.calls == ["configure", "activate", "deactivate", "close"]


@pytest.mark.parametrize(
    "velocity",
    [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf), (1.0, 2.0)],
)
def test_non_finite_or_wrong_length_velocity_is_refused(velocity: tuple[float, ...]) -> None:
    d = _in_state(DriverState.ACTIVE)
    with pytest.raises(LimitError, match="velocity"):
        d.write(Command(0, velocity, 0.0))  # type: ignore[arg-type]
    assert d.written == []
    assert d.stats.refused == 1
    assert isinstance(LimitError("x"), ValueError)


def test_non_finite_stamp_is_refused() -> None:
    d = _in_state(DriverState.ACTIVE)
    with pytest.raises(LimitError, match="stamp"):
        d.write(Command(0, (0.0, 0.0, 0.0), math.nan))


def test_command_seq_must_increase() -> None:
    d = _in_state(DriverState.ACTIVE)
    d.write(_cmd(3))
    for seq in (3, 2):
        with pytest.raises(LimitError, match="seq"):
            d.write(_cmd(seq))
    d.write(_cmd(10))  # gaps are fine
    assert [c.seq for c in d.written] == [3, 10]
    assert d.last_command_seq == 10
    assert d.stats.writes == 2
    assert d.stats.refused == 2


@settings(derandomize=True)
@given(st.tuples(st.floats(), st.floats(), st.floats()))
def test_a_command_is_accepted_exactly_when_every_component_is_finite(
    velocity: tuple[float, float, float],
) -> None:
    d = _in_state(DriverState.ACTIVE)
    if all(math.isfinite(v) for v in velocity):
        d.write(Command(0, velocity, 0.0))
        assert d.written[-1].velocity_mm_s == velocity
    else:
        with pytest.raises(LimitError):
            d.write(Command(0, velocity, 0.0))


def test_repeated_observation_seq_is_counted_stale_and_handed_on() -> None:
    d = _in_state(DriverState.ACTIVE)
    first = d.read()
    d.seq -= 1  # the transport repeats the last sample
    again = d.read()
    assert again.seq == first.seq
    assert d.stats.reads == 2
    assert d.stats.stale == 1
    assert d.stats.refused == 0


def test_observation_stamp_going_back_is_counted_stale() -> None:
    d = _in_state(DriverState.ACTIVE)
    d.read()
    d.stamp_s = -1.0
    d.read()
    assert d.stats.stale == 1


def test_observation_without_a_stamp_is_refused() -> None:
    d = _in_state(DriverState.ACTIVE)
    d.read()
    d.stamp_s = math.nan
    with pytest.raises(StaleDataError, match="NaN"):
        d.read()
    assert d.stats.refused == 1


def test_advance_runs_the_hook_and_checks_the_period() -> None:
    d = _in_state(DriverState.INACTIVE)
    d.advance(0.02)
    assert d.stamp_s == pytest.approx(0.02)
    for bad in (0.0, -0.02, math.nan, math.inf):
        with pytest.raises(ConfigError, match="period_s"):
            d.advance(bad)
    assert d.stats.advances == 1


def test_hook_errors_are_counted_and_propagate() -> None:
    d = RecordingDriver(fail=frozenset({"read"}))
    d.configure()
    with pytest.raises(OSError, match="read failed"):
        d.read()
    assert d.stats.errors == 1
    assert d.stats.reads == 0


def test_default_from_spec_takes_a_bare_name_only() -> None:
    assert isinstance(
        RecordingDriver.from_spec(parse_uri("sim", UriForm.NAME), DriverContext()), RecordingDriver
    )
    with pytest.raises(ConfigError, match="sim\\?seed=1"):
        RecordingDriver.from_spec(parse_uri("sim?seed=1", UriForm.NAME), DriverContext())


def test_repr_names_the_driver_and_its_state() -> None:
    assert repr(RecordingDriver()) == "<RecordingDriver 'recording' unconfigured>"
