"""hil-bench compare and hil-bench tune: the table, the plots, and a tuning compare reads."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from hil_bench.cli import main
from hil_bench.compare import (
    CSV_COLUMNS,
    TUNED_FILE,
    _cell,
    compare,
    load_cases,
    load_controllers,
    run_cell,
)
from hil_bench.errors import ConfigError


def test_compare_writes_the_table_and_plots_and_its_rows_are_the_direct_runs(
    tmp_path: Path,
) -> None:
    controllers = load_controllers("adrc,pid")
    cases = load_cases("static,jump")
    rows = compare(controllers, cases, [1, 2], tmp_path / "c", jobs=2, progress=False)
    assert len(rows) == 8
    for name in ("compare.csv", "compare.md", "case-static.png", "case-jump.png"):
        assert (tmp_path / "c" / name).stat().st_size > 0
    with (tmp_path / "c" / "compare.csv").open(newline="") as handle:
        table = list(csv.DictReader(handle))
    assert list(table[0]) == list(CSV_COLUMNS)
    for row in table:  # every cell again, directly, in this process
        case = next(c for c in cases if c.name == row["case"])
        controller = next(c for c in controllers if c.name == row["controller"])
        folder = tmp_path / "d" / f"{case.name}-{controller.name}-{row['seed']}"
        direct = run_cell(case, controller, int(row["seed"]), str(folder))
        for key in CSV_COLUMNS:
            if key != "out_dir":
                assert row[key] == _cell(direct[key]), (row["case"], row["controller"], key)
    markdown = (tmp_path / "c" / "compare.md").read_text()
    assert "| static | adrc | 2/2 |" in markdown


def test_the_tuning_command_writes_a_file_compare_accepts(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    tuned = tmp_path / "tuned.toml"
    code = main(
        ["tune", "--controllers", "pid", "--trials", "2", "--seeds", "1", "--out", str(tuned)]
    )
    assert code == 0
    text = tuned.read_text()
    assert "[pid.params]" in text
    assert "kp_mm_s_per_px" in text
    entries = load_controllers("adrc,pid", tuned)
    assert [e.kind for e in entries] == ["adrc", "pid"]
    out = tmp_path / "c"
    code = main(
        ["compare", "--controllers", "pid", "--cases", "static", "--seeds", "1",
         "--params", str(tuned), "--out", str(out), "--jobs", "1", "--no-progress"]
    )  # fmt: skip
    assert code == 0
    assert "| static | pid |" in (out / "compare.md").read_text()


def test_unknown_controllers_and_cases_are_refused_naming_them() -> None:
    with pytest.raises(ConfigError, match="unknown controller 'lqr'"):
        load_controllers("adrc,lqr")
    with pytest.raises(ConfigError, match="unknown case 'moon'"):
        load_cases("static,moon")


def test_the_committed_tuning_names_every_baseline() -> None:
    entries = load_controllers(
        "adrc,adrc_tuned,ladrc,pid,broyden,broyden_dynamic,kalman,true_jacobian", TUNED_FILE
    )
    assert {e.kind for e in entries} == {
        "adrc", "ladrc", "pid", "broyden", "broyden_dynamic", "kalman", "true_jacobian"
    }  # fmt: skip
