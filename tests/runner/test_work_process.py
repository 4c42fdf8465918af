"""A recording's work in a child process (:mod:`hil_bench.runner.work_process`): calls in
order, failures said at the close, a dead child or caller, and the same contract in this
process (:class:`LocalWork`)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from hil_bench.errors import ConfigError
from hil_bench.runner import work_process
from hil_bench.runner.work_process import LocalWork, WorkProcess
from tests.runner.work_samples import LineWork, NiceWork


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()


def test_a_child_runs_the_calls_in_order_and_says_what_it_did_at_the_close(
    tmp_path: Path,
) -> None:
    out = tmp_path / "lines.txt"
    work = WorkProcess(LineWork, {"path": str(out)}, name="test-work")
    for k in range(5):
        work.call("record", f"line {k}")
    result = work.close("done")  # (the child's prints went nowhere: the reply is whole)
    assert result.failure is None
    assert result.counts == {"lines": 5}
    assert _lines(out) == [*(f"line {k}" for k in range(5)), "done"]
    assert work.close() is result  # idempotent
    work.call("record", "after the close")  # dropped, never raises
    assert _lines(out)[-1] == "done"


def test_a_work_that_cannot_open_is_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"^\S+/none/lines.txt: its folder does not exist$"):
        WorkProcess(LineWork, {"path": str(tmp_path / "none" / "lines.txt")}, name="test-work")


@pytest.mark.parametrize("runner", ["child", "local"])
def test_a_call_that_raises_stops_the_recording_and_the_close_says_why(
    tmp_path: Path, runner: str
) -> None:
    out = tmp_path / "lines.txt"
    if runner == "child":
        work: WorkProcess | LocalWork = WorkProcess(LineWork, {"path": str(out)}, name="test")
    else:
        work = LocalWork(LineWork(str(out)))
    work.call("record", "kept")
    work.call("fail")  # (does not raise here)
    work.call("record", "dropped")
    result = work.close()
    assert result.failure == "ValueError: a bad batch"
    assert _lines(out) == ["kept", "closed"]  # the close still ran: what was recorded stays


def test_a_child_killed_mid_recording_is_told_at_the_close_and_never_raises(
    tmp_path: Path,
) -> None:
    work = WorkProcess(LineWork, {"path": str(tmp_path / "lines.txt")}, name="test-work")
    work.call("record", "kept")
    work.call("die")
    work.call("record", "lost")  # (the sender may meet a broken pipe: never raises)
    result = work.close()
    assert result.failure is not None
    assert result.failure.startswith("the recording process ended early")
    assert _lines(tmp_path / "lines.txt") == ["kept"]


@pytest.mark.parametrize("name", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_a_child_takes_no_group_signal_the_caller_decides_when_it_ends(
    tmp_path: Path, name: str
) -> None:
    work = WorkProcess(LineWork, {"path": str(tmp_path / "lines.txt")}, name="test-work")
    work.call("signal", name)
    work.call("record", f"after {name}")
    assert work.close().failure is None
    assert _lines(tmp_path / "lines.txt") == [f"after {name}", "closed"]


def test_a_call_that_does_not_pickle_stops_the_recording_and_the_close_says_why(
    tmp_path: Path,
) -> None:
    work = WorkProcess(LineWork, {"path": str(tmp_path / "lines.txt")}, name="test-work")
    work.call("record", "kept")
    work.call("record", lambda: "no pickle")
    work.call("record", "dropped")
    result = work.close()
    assert result.failure is not None
    assert "lambda" in result.failure
    assert "\n" not in result.failure
    assert _lines(tmp_path / "lines.txt") == ["kept", "closed"]


def test_arrays_reach_the_child_whole_and_writable_out_of_band(tmp_path: Path) -> None:
    frame = np.arange(480 * 640 * 3, dtype=np.uint32).astype(np.uint8).reshape(480, 640, 3)
    work = WorkProcess(LineWork, {"path": str(tmp_path / "lines.txt")}, name="test-work")
    work.call("array", frame)
    work.call("array", frame[:, ::2])  # (not contiguous: in the pickle itself)
    assert work.close().failure is None
    assert _lines(tmp_path / "lines.txt") == [
        f"(480, 640, 3) {int(frame.sum())} True",
        f"(480, 320, 3) {int(frame[:, ::2].sum())} True",
        "closed",
    ]


def test_a_child_whose_caller_died_closes_its_work_keeping_every_call_sent(
    tmp_path: Path,
) -> None:
    work = WorkProcess(LineWork, {"path": str(tmp_path / "lines.txt")}, name="test-work")
    work.call("record", "sent")
    work._stop_sender()  # every call is on the pipe; then the caller "dies": its end closes
    work._requests.close()
    assert work._child.wait(timeout=60) == 0
    assert _lines(tmp_path / "lines.txt") == ["sent", "closed"]


def test_a_child_that_falls_behind_stops_the_recording_instead_of_growing_memory(
    tmp_path: Path,
) -> None:
    out = tmp_path / "lines.txt"
    work = WorkProcess(LineWork, {"path": str(out)}, name="test-work")
    # holding the queue's lock (re-entrant) keeps the sender from taking anything: the
    # queue fills as it would behind a child that stopped reading
    with work._wake:
        for k in range(work_process.MAX_QUEUED_CALLS):
            work.call("record", f"line {k}")
        work.call("record", "one too many")  # the queue is full: dropped, failure kept
        work.call("record", "after it")  # dropped too
    result = work.close()
    assert result.failure == (
        f"the recording process fell {work_process.MAX_QUEUED_CALLS} calls behind; "
        "the rest was dropped"
    )
    # what was queued before is kept, and the file closed
    assert _lines(out) == [*(f"line {k}" for k in range(work_process.MAX_QUEUED_CALLS)), "closed"]


def test_a_child_runs_at_a_lower_priority_than_its_caller() -> None:
    work = WorkProcess(NiceWork, {}, name="test-work")
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    expected = min(19, mine + work_process.WORK_NICENESS)
    assert work.close().counts == {"niceness": expected}
