"""Real-time scheduling of the loop's thread: applied for a block, undone, refused in one line."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from hil_bench.errors import ConfigError
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario
from hil_bench.scheduling import SchedulingRequest, normally_scheduled, scheduled, share_the_cpu

linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux scheduling calls")


def _refuse_fifo(monkeypatch: pytest.MonkeyPatch) -> None:
    """``sched_setscheduler`` as an unprivileged process sees it."""

    def refuse(pid: int, policy: int, param: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)


@linux
def test_timer_slack_and_cpus_hold_in_the_block_and_are_undone_after() -> None:
    cpus_before = os.sched_getaffinity(0)
    one = min(cpus_before)
    with scheduled(SchedulingRequest(cpus=[one], timerslack_ns=1)) as holding:
        assert holding["cpus"] == [one]
        assert holding["timerslack_ns"] == 1
        assert os.sched_getaffinity(0) == {one}
    assert os.sched_getaffinity(0) == cpus_before
    with scheduled(SchedulingRequest()) as after:
        assert after["timerslack_ns"] != 1


@linux
def test_fifo_not_permitted_is_refused_in_one_line_saying_what_to_change(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _refuse_fifo(monkeypatch)
    with (
        pytest.raises(ConfigError) as caught,
        scheduled(SchedulingRequest(fifo_priority=10)),
    ):
        pass
    message = str(caught.value)
    assert message.startswith("run.realtime.fifo_priority = 10: SCHED_FIFO is not permitted")
    assert "CAP_SYS_NICE" in message
    assert "\n" not in message


@linux
def test_a_refusal_names_the_option_as_the_command_line_gave_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _refuse_fifo(monkeypatch)
    refused = pytest.raises(ConfigError, match=r"^--fifo-priority = 10: SCHED_FIFO is not permit")
    with (
        refused,
        scheduled(SchedulingRequest(fifo_priority=10), {"fifo_priority": "--fifo-priority"}),
    ):
        pass


@linux
def test_fifo_is_asked_for_at_its_priority_and_the_old_policy_put_back(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[tuple[int, int]] = []
    monkeypatch.setattr(
        os, "sched_setscheduler", lambda pid, policy, param: calls.append((policy, param[0]))
    )
    before = os.sched_getscheduler(0), os.sched_getparam(0)[0]
    with scheduled(SchedulingRequest(fifo_priority=20)):
        assert calls == [(os.SCHED_FIFO, 20)]
    assert calls[-1] == before


@linux
def test_cpus_this_process_cannot_use_are_refused_naming_the_ones_it_can() -> None:
    refused = pytest.raises(ConfigError, match=r"run\.realtime\.cpus = \[4095\]: not permitted")
    with refused, scheduled(SchedulingRequest(cpus=[4095])):
        pass


@linux
def test_a_real_time_run_refused_its_scheduling_makes_no_run_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _refuse_fifo(monkeypatch)
    scenario, path = load_scenario(
        "paper-static", ["run.time_mode=realtime", "run.realtime.fifo_priority=10"]
    )
    with pytest.raises(ConfigError, match="SCHED_FIFO is not permitted"):
        run_scenario(scenario, tmp_path / "run", base_dir=path.parent)
    assert not (tmp_path / "run").exists()


def test_an_empty_cpu_list_is_refused_at_load() -> None:
    with pytest.raises(ConfigError, match=r"run\.realtime\.cpus"):
        load_scenario("paper-static", ["run.realtime.cpus=[]"])


@linux
def test_cpus_of_which_some_are_not_allowed_are_refused_not_narrowed() -> None:
    allowed = os.sched_getaffinity(0)
    asked = [min(allowed), 4095]
    refused = pytest.raises(ConfigError, match=r"CPU \[4095\] not allowed")
    with refused, scheduled(SchedulingRequest(cpus=asked)):
        pass
    assert os.sched_getaffinity(0) == allowed


def test_a_timer_slack_beyond_a_second_is_refused_at_load() -> None:
    with pytest.raises(ConfigError, match=r"timerslack_ns"):
        load_scenario("paper-static", ["run.realtime.timerslack_ns=5000000000"])


class _FakePolicy:
    """The calling thread's policy, as ``os.sched_getscheduler``/``sched_setscheduler`` see it."""

    def __init__(self, policy: int, priority: int) -> None:
        self.policy, self.priority = policy, priority
        self.calls: list[tuple[int, int]] = []

    def get(self, pid: int) -> int:
        return self.policy

    def param(self, pid: int) -> os.sched_param:
        return os.sched_param(self.priority)

    def set(self, pid: int, policy: int, param: os.sched_param) -> None:
        self.calls.append((policy, param.sched_priority))
        self.policy, self.priority = policy, param.sched_priority


def _fake(monkeypatch: pytest.MonkeyPatch, policy: int, priority: int) -> _FakePolicy:
    fake = _FakePolicy(policy, priority)
    monkeypatch.setattr(os, "sched_getscheduler", fake.get)
    monkeypatch.setattr(os, "sched_getparam", fake.param)
    monkeypatch.setattr(os, "sched_setscheduler", fake.set)
    return fake


@linux
def test_a_block_run_normally_from_a_fifo_thread_gets_its_fifo_back_after(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fake = _fake(monkeypatch, os.SCHED_FIFO, 40)
    with normally_scheduled():
        assert (fake.policy, fake.priority) == (os.SCHED_OTHER, 0)  # a process started here
    assert (fake.policy, fake.priority) == (os.SCHED_FIFO, 40)


@linux
def test_a_normal_thread_is_left_as_it_is(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = _fake(monkeypatch, os.SCHED_OTHER, 0)
    with normally_scheduled():
        pass
    share_the_cpu()
    assert fake.calls == []


@linux
def test_a_thread_that_inherited_fifo_shares_the_cpu_for_good(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fake = _fake(monkeypatch, os.SCHED_FIFO, 40)
    share_the_cpu()
    assert fake.calls == [(os.SCHED_OTHER, 0)]
