"""Each consumer of a run log reads only the columns it declares (what finish_run reads)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hil_bench.cli import main
from hil_bench.telemetry import (
    RUN_LOG_FILENAME,
    SUMMARY_COLUMNS,
    read_run_log,
    read_run_meta,
    summarize_run,
)
from hil_bench.telemetry.figures import (
    FIGURE_COLUMNS,
    FIGURE_KINDS,
    write_figures,
    write_probe_figure,
)
from hil_bench.telemetry.timing_report import (
    TIMING_REPORT_COLUMNS,
    format_timing_report,
    timing_report,
)
from hil_bench.telemetry.verdicts import UNITS, VERDICT_COLUMNS, judge


class _Spy(dict[str, Any]):
    """A column mapping that notes every column asked for."""

    def __init__(self, columns: dict[str, Any]) -> None:
        super().__init__(columns)
        self.asked: set[str] = set()

    def __getitem__(self, key: str) -> Any:
        self.asked.add(key)
        return super().__getitem__(key)

    def get(self, key: str, default: Any = None) -> Any:
        self.asked.add(key)
        return super().get(key, default)

    def __contains__(self, key: object) -> bool:
        self.asked.add(str(key))
        return super().__contains__(key)


def _asked(log: dict[str, Any], use: Callable[[_Spy], object]) -> set[str]:
    spy = _Spy(log)
    use(spy)
    return spy.asked


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("columns") / "run"
    argv = ["run", "paper-static", "--lockstep", "--set", "run.duration_s=2.0"]
    assert main([*argv, "--out", str(out), "--no-figures", "--no-progress"]) in (0, 1)
    return out


def test_the_summary_and_the_verdicts_read_only_their_declared_columns(run_dir: Path) -> None:
    log = read_run_log(run_dir / RUN_LOG_FILENAME)
    summary = summarize_run(log, threshold_px=2.0, tail_s=0.5)
    asked = _asked(log, lambda c: summarize_run(c, threshold_px=2.0, tail_s=0.5))
    assert asked <= SUMMARY_COLUMNS
    limits = {name: 1.0 for name in UNITS}
    asked = _asked(log, lambda c: judge(limits, summary, c, {}, None))
    assert asked <= VERDICT_COLUMNS
    assert "stale" in asked  # (the criteria were all judged)


@pytest.mark.parametrize("kind", sorted(FIGURE_KINDS))
def test_the_figures_read_only_their_declared_columns(
    run_dir: Path, tmp_path: Path, kind: str
) -> None:
    log = read_run_log(run_dir / RUN_LOG_FILENAME)
    assert _asked(log, lambda c: write_figures(c, tmp_path, kind)) <= FIGURE_COLUMNS
    probe = read_run_meta(run_dir)["probe"]
    assert _asked(log, lambda c: write_probe_figure(c, probe, tmp_path)) <= FIGURE_COLUMNS


def test_a_log_read_for_some_columns_holds_those_columns_as_a_whole_read_does(
    run_dir: Path,
) -> None:
    whole = read_run_log(run_dir / RUN_LOG_FILENAME)
    wanted = SUMMARY_COLUMNS | {"not_a_column"}
    some = read_run_log(run_dir / RUN_LOG_FILENAME, wanted)
    assert list(some) == [name for name in whole if name in wanted]  # in file order
    for name, values in some.items():
        np.testing.assert_array_equal(values, whole[name], err_msg=name)
        assert values.dtype == whole[name].dtype


def test_the_declared_columns_give_the_same_summary_verdicts_and_figures_as_all(
    run_dir: Path, tmp_path: Path
) -> None:
    whole = read_run_log(run_dir / RUN_LOG_FILENAME)
    declared = read_run_log(
        run_dir / RUN_LOG_FILENAME, SUMMARY_COLUMNS | VERDICT_COLUMNS | FIGURE_COLUMNS
    )
    assert len(declared) < len(whole)
    summary = summarize_run(whole, threshold_px=2.0, tail_s=0.5)
    assert summarize_run(declared, threshold_px=2.0, tail_s=0.5) == summary
    limits = {name: 1.0 for name in UNITS}
    assert judge(limits, summary, declared, {}, None) == judge(limits, summary, whole, {}, None)
    probe = read_run_meta(run_dir)["probe"]
    for kind in sorted(FIGURE_KINDS):
        written = {}
        for name, columns in (("whole", whole), ("declared", declared)):
            folder = tmp_path / kind / name
            paths = write_figures(columns, folder, kind)
            paths.append(write_probe_figure(columns, probe, folder))
            written[name] = {p.name: p.read_bytes() for p in paths}
        assert written["declared"] == written["whole"], kind  # the same pixels


def test_the_timing_report_reads_only_its_declared_columns(run_dir: Path) -> None:
    whole = read_run_log(run_dir / RUN_LOG_FILENAME)
    declared = read_run_log(run_dir / RUN_LOG_FILENAME, TIMING_REPORT_COLUMNS)
    assert _asked(whole, lambda c: timing_report(c, 0.02, {})) <= TIMING_REPORT_COLUMNS
    assert format_timing_report(timing_report(declared, 0.02, {})) == format_timing_report(
        timing_report(whole, 0.02, {})
    )
