"""``hil-bench plant --transport socket`` as a real process, driven over loopback."""

from __future__ import annotations

import queue
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from drivers.socket import SocketDriver
from drivers.types import Command
from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario

STARTUP_TIMEOUT_S = 30.0


class PlantProcess:
    """The plant server process; its stdout lines are read in a thread."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hil_bench.cli",
                "plant",
                "--transport",
                "socket",
                "--port",
                "0",
                *args,
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        self.lines: queue.Queue[str | None] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def wait_for(self, pattern: str) -> re.Match[str]:
        while True:
            line = self.lines.get(timeout=STARTUP_TIMEOUT_S)
            if line is None:
                pytest.fail(f"the plant exited before printing {pattern!r}: {self.seen}")
            self.seen.append(line)
            match = re.search(pattern, line)
            if match:
                return match

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=STARTUP_TIMEOUT_S)


@pytest.fixture
def plant() -> Iterator[PlantProcess]:
    process = PlantProcess()
    yield process
    if process.proc.poll() is None:
        process.proc.kill()
        process.proc.wait()


def test_the_plant_process_announces_its_port_serves_a_run_and_stops_on_sigterm(
    plant: PlantProcess, tmp_path: Path
) -> None:
    match = plant.wait_for(r"listening on (\S+):(\d+)")
    host, port = match.group(1), int(match.group(2))
    assert host == "127.0.0.1"
    scenario, path = load_scenario(
        "paper-static", [f'run.driver="socket://{host}:{port}"', "run.duration_s=1.0"]
    )
    result = run_scenario(scenario, tmp_path, base_dir=path.parent, figures=False)
    assert result.reason == "duration"
    assert result.summary.samples - result.summary.probe_samples == 50
    plant.wait_for("said goodbye; robot stopped")
    assert plant.stop() == 0
    plant.wait_for("hil-bench plant: stopped")


def test_a_controller_killed_mid_run_leaves_the_plant_stopped_and_free(plant: PlantProcess) -> None:
    match = plant.wait_for(r"listening on (\S+):(\d+)")
    host, port = match.group(1), int(match.group(2))
    script = (
        "import os, sys\n"
        "from drivers.socket import SocketDriver\n"
        "from drivers.types import Command\n"
        f"d = SocketDriver({host!r}, {port}, time_mode='realtime')\n"
        "d.configure(); d.activate(); d.write(Command(0, (50.0, 0.0, 0.0), 0.0)); d.read()\n"
        "print('moving', flush=True)\n"
        "os.kill(os.getpid(), 9)\n"
    )
    controller = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=STARTUP_TIMEOUT_S,
        check=False,
    )
    assert "moving" in controller.stdout
    assert controller.returncode == -signal.SIGKILL
    plant.wait_for("link closed; robot stopped")
    with SocketDriver(host, port) as driver:  # the robot is free for the next controller
        driver.write(Command(0, (1.0, 0.0, 0.0), 0.0))
        driver.advance(0.02)
        assert driver.read().robot_state is not None
    assert plant.stop() == 0


def test_a_non_loopback_address_is_refused_without_allow_remote() -> None:
    process = PlantProcess("--host", "0.0.0.0")
    assert process.proc.wait(timeout=STARTUP_TIMEOUT_S) == 2
    output = []
    while (line := process.lines.get(timeout=STARTUP_TIMEOUT_S)) is not None:
        output.append(line)
    assert any("allow-remote" in line for line in output)


def _fifo_permitted() -> bool:
    probe = "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"
    try:
        return subprocess.run([sys.executable, "-c", probe], check=False).returncode == 0
    except OSError:
        return False


@pytest.mark.skipif(
    not sys.platform.startswith("linux") or not _fifo_permitted(),
    reason="SCHED_FIFO needs Linux and root, CAP_SYS_NICE or an rtprio limit",
)
def test_a_fifo_plant_runs_its_command_path_fifo_and_its_camera_normal() -> None:
    import os

    process = PlantProcess("--fifo-priority", "10", "--camera-port", "0")
    try:
        process.wait_for("servo and commands SCHED_FIFO at priority 10")
        process.wait_for(r"camera stream HBCF/1 listening")
        pid = process.proc.pid
        assert os.sched_getscheduler(pid) == os.SCHED_FIFO  # (threads started inherit it)
        assert os.sched_getparam(pid).sched_priority == 10
        children = [
            int(entry)
            for entry in os.listdir("/proc")
            if entry.isdigit()
            and Path(f"/proc/{entry}/stat").exists()
            and int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1]) == pid
            and b"spawn_main" in Path(f"/proc/{entry}/cmdline").read_bytes()
        ]
        assert children, "no render child"
        for child in children:  # every thread of it, those its imports started included
            for tid in os.listdir(f"/proc/{child}/task"):
                assert os.sched_getscheduler(int(tid)) == os.SCHED_OTHER, tid
            assert os.getpriority(os.PRIO_PROCESS, child) >= 10  # nice +10 over the server
    finally:
        assert process.stop() == 0
