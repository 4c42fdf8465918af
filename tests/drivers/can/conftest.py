"""CAN test fixtures: an in-process plant node on a virtual bus, and the cross-process set-up.

* :func:`virtual_node` -- ``serve_can`` in a thread on a fresh ``virtual`` channel;
* :func:`remote_bus` -- a ``can_remote`` server subprocess on 127.0.0.1 (a free
  port, read back from its log) with a virtual bus behind it, and
  ``hil-bench plant --transport can --can-interface remote`` as a second
  subprocess; both are ended with SIGTERM.

Every wait is bounded: subprocess output is read line by line until the line
that says it listens, with a deadline; nothing sleeps.
"""

from __future__ import annotations

import itertools
import os
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import pytest

from drivers.can.node import serve_can
from hil_bench.scenarios import load_scenario
from hil_bench.server import PlantServerCore
from tests.helpers import core_for

TIMEOUT_S = 5.0  # every blocking wait in these tests gives up after this
START_TIMEOUT_S = 30.0  # a subprocess must say it listens within this
_CHANNELS = itertools.count()


def fresh_channel(prefix: str = "hilbench-test") -> str:
    """A virtual channel name no other test uses."""
    return f"{prefix}-{os.getpid()}-{next(_CHANNELS)}"


@dataclass
class VirtualNode:
    """A plant node serving in a thread on a virtual channel."""

    core: PlantServerCore
    channel: str
    announced: list[str]
    log_path: Path | None


@contextmanager
def virtual_node(
    overrides: tuple[str, ...] = (), log_path: Path | None = None, **core_kwargs: Any
) -> Iterator[VirtualNode]:
    """``serve_can`` on a fresh virtual channel, in a thread, until the block ends."""
    scenario, path = load_scenario("paper-static", list(overrides))
    core = core_for(scenario, path.parent, **core_kwargs)
    channel = fresh_channel()
    announced: list[str] = []
    ready = threading.Event()
    stop = threading.Event()

    def announce(text: str) -> None:
        announced.append(text)
        ready.set()

    errors: list[BaseException] = []

    def run() -> None:
        try:
            serve_can(
                core,
                interface="virtual",
                channel=channel,
                bitrate=None,
                log_path=None if log_path is None else str(log_path),
                announce=announce,
                stop=stop,
            )
        except BaseException as exc:
            errors.append(exc)
            ready.set()
            raise

    thread = threading.Thread(target=run, name="can-node", daemon=True)
    thread.start()
    assert ready.wait(TIMEOUT_S), "the CAN node did not announce itself"
    assert not errors, errors
    try:
        yield VirtualNode(core, channel, announced, log_path)
    finally:
        stop.set()
        thread.join(TIMEOUT_S)
        core.close()
        assert not thread.is_alive(), "the CAN node did not stop"
        assert not errors, errors


@pytest.fixture
def node() -> Iterator[VirtualNode]:
    with virtual_node() as n:
        yield n


# -- across processes --------------------------------------------------------------------------
def _read_until(
    stream: IO[str], pattern: str, proc: subprocess.Popen[str], seen: list[str]
) -> re.Match[str]:
    """Read lines until one matches ``pattern`` (bounded by a watchdog that kills ``proc``)."""
    timer = threading.Timer(START_TIMEOUT_S, proc.kill)
    timer.start()
    try:
        for line in stream:
            seen.append(line.rstrip())
            match = re.search(pattern, line)
            if match:
                return match
    finally:
        timer.cancel()
    raise AssertionError(f"{proc.args!r} ended before printing {pattern!r}:\n" + "\n".join(seen))


def _drain(stream: IO[str], seen: list[str]) -> None:
    for line in stream:
        seen.append(line.rstrip())


def _start(args: list[str], pattern: str) -> tuple[subprocess.Popen[str], re.Match[str], list[str]]:
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=Path(__file__).resolve().parents[3],
    )
    assert proc.stdout is not None
    seen: list[str] = []
    match = _read_until(proc.stdout, pattern, proc, seen)
    threading.Thread(target=_drain, args=(proc.stdout, seen), daemon=True).start()
    return proc, match, seen


def terminate(proc: subprocess.Popen[str]) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            return proc.wait(TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(TIMEOUT_S)
            raise AssertionError(f"{proc.args!r} did not stop on SIGTERM") from None
    return int(proc.returncode)


@dataclass
class RemoteBus:
    """A can_remote server and a plant node behind it, both subprocesses."""

    url: str
    plant_log: Path
    plant_output: list[str]
    server_output: list[str]
    plant: subprocess.Popen[str]
    server: subprocess.Popen[str] | None = None


@contextmanager
def remote_bus(
    tmp: Path, plant_args: tuple[str, ...] = (), *, plant_may_die: bool = False
) -> Iterator[RemoteBus]:
    """``python -m can_remote`` on 127.0.0.1 (free port) + ``hil-bench plant`` on it.

    ``plant_may_die``: the test kills or stops the plant itself (no clean exit asked).
    """
    server, match, server_seen = _start(
        [
            sys.executable,
            "-m",
            "can_remote",
            "-i",
            "virtual",
            "-c",
            fresh_channel("remote"),
            "-H",
            "127.0.0.1",
            "-p",
            "0",
        ],
        r"ws://localhost:(\d+)/",
    )
    url = f"ws://127.0.0.1:{match.group(1)}"
    plant_log = tmp / "plant.blf"
    try:
        plant, _, plant_seen = _start(
            [
                sys.executable,
                "-m",
                "hil_bench.cli",
                "plant",
                "--transport",
                "can",
                "--can-interface",
                "remote",
                "--can-channel",
                url,
                "--can-log",
                str(plant_log),
                *plant_args,
            ],
            r"CAN node on remote",
        )
        try:
            yield RemoteBus(url, plant_log, plant_seen, server_seen, plant, server)
        finally:
            if plant_may_die:
                plant.kill()
                plant.wait()
            else:
                code = terminate(plant)
                assert code == 0, "\n".join(plant_seen)
    finally:
        terminate(server)


@pytest.fixture(scope="module")
def remote(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RemoteBus]:
    with remote_bus(tmp_path_factory.mktemp("can-remote")) as bus:
        yield bus
