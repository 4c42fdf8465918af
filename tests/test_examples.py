"""examples/minimal_client.py, written from docs/protocol.md alone, drives a plant server."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.drivers.socket.conftest import running_server

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "minimal_client.py"


def test_the_minimal_client_brings_the_hand_to_the_target_and_says_goodbye() -> None:
    assert len(EXAMPLE.read_text().splitlines()) < 150
    with running_server() as server:
        host, port = server.address
        run = subprocess.run(
            [sys.executable, str(EXAMPLE), host, str(port)],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert server.wait_idle(5.0)  # it said BYE: the robot is free again
    assert run.returncode == 0, run.stderr
    final = float(run.stdout.splitlines()[-1].split()[-2])
    assert final < 10.0  # inside the paper's threshold
    assert server.stats.errors == {}  # nothing it sent was refused


def test_the_minimal_client_uses_the_standard_library_only() -> None:
    imports = [
        line.split()[1]
        for line in EXAMPLE.read_text().splitlines()
        if line.startswith(("import ", "from "))
    ]
    assert set(imports) <= {"__future__", "math", "socket", "sys", "time"}
