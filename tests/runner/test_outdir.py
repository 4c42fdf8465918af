"""Run folders never mix: exclusive default folders, refused reuse, one-line errors."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hil_bench.errors import ConfigError
from hil_bench.runner.outdir import claim_run_dir, new_run_dir


def test_runs_in_the_same_second_get_different_folders(tmp_path: Path) -> None:
    now = 1_800_000_000.0
    first, second, third = (new_run_dir(tmp_path / "runs", now) for _ in range(3))
    assert len({first, second, third}) == 3
    assert second.name == f"{first.name}-2"
    assert third.name == f"{first.name}-3"


def test_a_folder_that_holds_a_run_is_refused(tmp_path: Path) -> None:
    (tmp_path / "run.csv").write_text("sample\n")
    with pytest.raises(ConfigError, match="already holds a run"):
        claim_run_dir(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_folder_is_a_one_line_config_error(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(ConfigError, match="cannot create the run folder"):
        claim_run_dir(locked / "run")


def test_a_file_in_the_way_is_a_config_error(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(ConfigError, match="cannot create the run folder"):
        claim_run_dir(tmp_path / "file" / "run")


def test_two_runs_launched_at_once_with_the_default_out_both_complete_apart(
    tmp_path: Path,
) -> None:
    command = [
        sys.executable,
        "-m",
        "hil_bench.cli",
        "run",
        "--set",
        "run.duration_s=0.2",
        "--set",
        "expect={}",
        "--no-figures",
        "--no-progress",
    ]
    runs = [
        subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        for _ in range(2)
    ]
    for run in runs:
        run.communicate(timeout=120)
        assert run.returncode == 0
    folders = sorted((tmp_path / "runs" / "paper-static").iterdir())
    assert len(folders) == 2
    for folder in folders:
        lines = (folder / "run.csv").read_text().splitlines()
        # the header, the probe's 65 samples and the approach's ten, nothing mixed in
        assert len(lines) == 1 + 65 + 10
