"""``hil-bench``: any HilBenchError is one line on stderr and exit status 2, never a traceback."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from hil_bench.cli import main


def test_a_plant_server_that_is_not_there_is_one_line_naming_its_address(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        port = probe.getsockname()[1]  # nothing listens here once the block ends
    code = main(["run", "--driver", f"socket://127.0.0.1:{port}", "--out", str(tmp_path / "r")])
    lines = capsys.readouterr().err.splitlines()
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(
        f"hil-bench: error: cannot connect to the plant server 127.0.0.1:{port}: "
    )
    assert not (tmp_path / "r").exists()  # nothing written for a run that never started
