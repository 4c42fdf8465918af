"""hil-bench summarize: a killed run's summary, verdicts and figures rebuilt from its log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hil_bench.cli import main
from hil_bench.errors import ConfigError
from hil_bench.runner.result import RunResult
from hil_bench.runner.summarize import summarize_run_dir
from hil_bench.telemetry import read_run_meta
from hil_bench.telemetry.verdicts import EXIT_ERROR
from tests.runner.conftest import run_shipped


def test_a_finished_run_summarizes_to_the_same_numbers(tmp_path: Path) -> None:
    result, _ = run_shipped("paper-static", tmp_path)
    again = summarize_run_dir(tmp_path, figures=False)
    assert again.summary == result.summary
    assert again.verdicts == result.verdicts
    assert again.exit_code == result.exit_code == 0


def test_a_run_from_before_the_probe_default_still_summarizes(tmp_path: Path) -> None:
    import json

    result, _ = run_shipped("paper-static", tmp_path, ('controller.pairing="preset"',))
    meta_path = tmp_path / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["scenario"]["controller"]["pairing"] = "auto"  # what such a run's meta.json says
    meta_path.write_text(json.dumps(meta))
    again = summarize_run_dir(tmp_path, figures=False)
    assert again.summary == result.summary


# A lockstep run SIGKILLed after its 250th row. The writer's wall clock (time.monotonic)
# is replaced by one that moves 10 ms per row written, so the kill comes 2.5 s of "wall
# time" into the run, and the 0.1 s flush bound says which rows must be on disk (the
# writer's flusher thread, on the real clock, may have handed over more).
_KILLED_RUN = """
import os, signal, sys, time
fake_s = [0.0]
time.monotonic = lambda: fake_s[0]
from hil_bench.telemetry import runlog
write = runlog.RunLogWriter.write
def dying_write(self, row):
    write(self, row)
    fake_s[0] += 0.01
    if self.rows_written == 250:
        os.kill(os.getpid(), signal.SIGKILL)  # no clean-up runs
runlog.RunLogWriter.write = dying_write
from hil_bench.cli import main
main(["run", "--out", sys.argv[1], "--no-figures", "--no-progress"])
"""


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_a_killed_run_keeps_its_log_and_summarize_rebuilds_the_rest(tmp_path: Path) -> None:
    from hil_bench.runner.run import LOCKSTEP_FLUSH_S
    from hil_bench.telemetry import read_run_log

    out = tmp_path / "killed"
    run = subprocess.run(
        [sys.executable, "-c", _KILLED_RUN, str(out)], capture_output=True, timeout=120
    )
    assert run.returncode == -9
    assert "stop_reason" not in read_run_meta(out)  # it never finished
    # every row written more than the flush bound before the kill is there, in order
    kept = read_run_log(out / "run.csv")["sample"]
    lost_at_most = round(LOCKSTEP_FLUSH_S / 0.01)
    assert 250 - lost_at_most <= len(kept) <= 250  # (the flusher thread may have run)
    assert list(kept) == list(range(int(kept[0]), int(kept[0]) + len(kept)))
    result = summarize_run_dir(out)
    assert result.reason == "killed"
    assert result.exit_code == EXIT_ERROR
    assert result.summary.samples == len(kept)
    assert result.figures  # drawn from the log
    meta = read_run_meta(out)
    assert meta["stop_reason"] == "killed"
    assert meta["summary"]["samples"] == len(kept)


def test_a_folder_without_a_run_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ConfigError, match=r"no run\.csv"):
        summarize_run_dir(tmp_path)
    assert main(["summarize", str(tmp_path)]) == 2
    assert capsys.readouterr().err.startswith("hil-bench: error: ")


def test_a_runs_end_reads_the_columns_it_kept_equal_to_its_log(
    static_analytic: tuple[RunResult, dict[str, object]],
) -> None:
    import numpy as np
    from numpy.testing import assert_array_equal

    from hil_bench.runner.result import RUN_END_COLUMNS, run_end_columns
    from hil_bench.telemetry import read_run_log

    result, _ = static_analytic  # (with figures: their columns are kept too)
    assert run_end_columns(figures=True) <= result.columns.keys()
    assert result.columns["sample"].dtype == np.float64  # kept; read back it is int64
    logged = read_run_log(result.log_path, result.columns.keys())
    assert set(logged) == set(result.columns)
    for name, values in result.columns.items():
        if name in RUN_END_COLUMNS:  # (the summary's, verdicts' and timing's: bit for bit)
            assert_array_equal(values, logged[name].astype(np.float64), err_msg=name)
        else:  # (the figures' own: float32, 4 bytes a cell)
            assert values.dtype == np.float32, name
            assert_array_equal(values, logged[name].astype(np.float32), err_msg=name)
