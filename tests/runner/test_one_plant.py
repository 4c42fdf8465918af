"""One plant path: a run over sim and a run over the socket are the same plant."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tests.drivers.socket.conftest import running_server
from tests.runner.conftest import TIMING_COLUMNS, run_shipped


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.parametrize("scenario", ["paper-static", "paper-experiment"])
def test_sim_and_socket_runs_give_identical_logs_in_every_non_timing_column(
    scenario: str, tmp_path: Path
) -> None:
    _, sim = run_shipped(scenario, tmp_path / "sim", ("run.seed=1",))
    with running_server(scenario=scenario) as server:
        host, port = server.address
        _, wire = run_shipped(
            scenario, tmp_path / "socket", ("run.seed=1", f'run.driver="socket://{host}:{port}"')
        )
    assert set(sim) == set(wire)
    assert len(sim["sample"]) == len(wire["sample"]) > 30
    for column in sorted(set(sim) - TIMING_COLUMNS - {"e2e_latency_s"}):
        different = [
            k
            for k, (a, b) in enumerate(zip(sim[column], wire[column], strict=True))
            if not _same(a, b)
        ]
        assert not different, f"{column} differs at samples {different[:5]}"


def test_the_probe_runs_the_same_over_sim_and_the_socket(tmp_path: Path) -> None:
    # the camera turned half-way round, a calibration-free controller; the plant
    # server's scenario has the same camera, the controller's is told nothing of it
    camera = ("plant.camera.roll_deg=180", 'controller.pairing="probe"', "run.seed=1")
    _, sim = run_shipped("paper-static", tmp_path / "sim", camera)
    with running_server(overrides=camera[:1]) as server:
        host, port = server.address
        _, wire = run_shipped(
            "paper-static",
            tmp_path / "socket",
            (*camera, f'run.driver="socket://{host}:{port}"'),
        )
    for column in ("cmd_vx_mm_s", "cmd_vy_mm_s", "true_hand_x_px", "true_error_px"):
        assert all(_same(a, b) for a, b in zip(sim[column], wire[column], strict=True)), column
    assert sim["true_error_px"][-1] < 2.0
