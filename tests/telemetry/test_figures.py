"""Figures: valid PNGs for every kind, also when ground truth is blank."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hil_bench.errors import ConfigError
from hil_bench.telemetry import RUN_LOG_COLUMNS, RunLogWriter, read_run_log, write_figures
from hil_bench.telemetry.figures import FIGURE_KINDS

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def synthetic_run(n: int, h_s: float = 0.01, circle: bool = False) -> dict[str, np.ndarray]:
    """A first-order hand following p* with a TD-like ramp and +-5 px noise; all columns."""
    rng = np.random.default_rng(0)
    k = np.arange(n)
    t_s = k * h_s
    if circle:
        ref = np.stack([150 * np.sin(t_s / 5), 150 * np.cos(t_s / 5)], axis=1)
    else:
        ref = np.tile([200.0, -100.0], (n, 1))
    x1 = np.zeros((n, 2))
    hand = np.zeros((n, 2))
    for i in range(1, n):
        x1[i] = x1[i - 1] + h_s * 3.0 * (ref[i] - x1[i - 1])
        hand[i] = hand[i - 1] + h_s * 5.0 * (x1[i - 1] - hand[i - 1])
    noise = np.clip(rng.normal(0, 5 / 3, (n, 2)), -5, 5)
    u = 5.0 * (x1 - hand) / 0.5
    cols: dict[str, np.ndarray] = {
        "sample": k,
        "t_s": t_s,
        "period_s": np.full(n, h_s) + rng.normal(0, 1e-5, n),
        "overrun": np.zeros(n, dtype=np.int64),
        "latency_s": np.full(n, np.nan),
    }
    for j, a in enumerate("xy"):
        cols[f"ref_{a}_px"] = ref[:, j]
        cols[f"true_ref_{a}_px"] = ref[:, j]
        cols[f"hand_{a}_px"] = hand[:, j] + noise[:, j]
        cols[f"true_hand_{a}_px"] = hand[:, j]
        cols[f"td_x1_{a}_px"] = x1[:, j]
        cols[f"td_x2_{a}_px_s"] = np.gradient(x1[:, j], h_s)
        cols[f"eso_z1_{a}_px"] = hand[:, j]
        cols[f"eso_z2_{a}_px_s"] = 0.9 * np.gradient(hand[:, j], h_s) - 0.5 * u[:, j]
        cols[f"dist_true_{a}_px_s"] = np.gradient(hand[:, j], h_s) - 0.5 * u[:, j]
        cols[f"u_{a}_mm_s"] = u[:, j]
        cols[f"cmd_v{a}_mm_s"] = u[:, j]
    cols["cmd_vz_mm_s"] = np.zeros(n)
    cols["error_px"] = np.hypot(*(ref - hand - noise).T)
    cols["true_error_px"] = np.hypot(*(ref - hand).T)
    cols["period_error_s"] = cols["period_s"] - h_s
    for name in ("t_acquire_s", "t_detect_s", "t_control_s", "t_send_s"):
        cols[name] = np.abs(rng.normal(1e-4, 2e-5, n))
    return cols


def _assert_pngs(paths: list[Path], names: tuple[str, ...]) -> None:
    assert [p.stem for p in paths] == [*names, "timing"]
    for path in paths:
        data = path.read_bytes()
        assert data[:8] == PNG_SIGNATURE, path
        assert len(data) > 10_000, path  # not a blank canvas


@pytest.mark.parametrize("kind", ["static", "circle"])
def test_simulation_figures_are_valid_pngs(tmp_path: Path, kind: str) -> None:
    run = synthetic_run(3000, circle=kind == "circle")
    paths = write_figures(run, tmp_path / "figs", kind)  # type: ignore[arg-type]
    _assert_pngs(paths, FIGURE_KINDS[kind])


def test_experiment_figures_from_a_log_file_with_blank_ground_truth(tmp_path: Path) -> None:
    run = synthetic_run(20, h_s=0.1)
    with RunLogWriter(tmp_path / "run.csv") as log:
        for i in range(20):
            log.write(
                {
                    name: (None if name.startswith(("true_", "dist_true")) else run[name][i].item())
                    for name in RUN_LOG_COLUMNS
                    if name in run
                }
            )
    columns = read_run_log(tmp_path / "run.csv")
    assert np.isnan(columns["true_hand_x_px"]).all()
    paths = write_figures(columns, tmp_path, "experiment")
    _assert_pngs(paths, FIGURE_KINDS["experiment"])


def test_figures_survive_missing_columns(tmp_path: Path) -> None:
    run = {"t_s": np.arange(50) * 0.02, "hand_x_px": np.linspace(0, 10, 50)}
    paths = write_figures(run, tmp_path, "static")
    assert [p.stem for p in paths] == list(FIGURE_KINDS["static"])  # no timing data, no timing.png
    assert all(p.read_bytes()[:8] == PNG_SIGNATURE for p in paths)


def test_unknown_kind_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="'spiral'"):
        write_figures({}, tmp_path, "spiral")  # type: ignore[arg-type]


def test_a_long_signal_is_drawn_as_its_envelope_keeping_every_extreme() -> None:
    from hil_bench.telemetry.figures import envelope

    rng = np.random.default_rng(5)
    x = np.arange(60_000, dtype=np.float64) * 0.02
    y = rng.normal(size=60_000)
    y[12_345], y[40_000] = 50.0, -60.0  # one-sample spikes
    y[100:200] = np.nan
    ex, ey = envelope(x, y, max_points=4000)
    assert ex.shape == ey.shape
    assert ey.shape[0] <= 4000
    assert np.all(np.diff(ex) >= 0)  # in order
    assert np.nanmax(ey) == 50.0
    assert np.nanmin(ey) == -60.0
    short_x, short_y = envelope(x[:100], y[:100], max_points=4000)
    assert np.array_equal(short_y, y[:100], equal_nan=True)  # short: drawn as it is
    assert short_x.shape[0] == 100
