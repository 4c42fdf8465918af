"""The layer contract in pyproject.toml holds, and it catches an upward import."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
pytestmark = pytest.mark.skipif(not LINT_IMPORTS.exists(), reason="import-linter not installed")


def _lint(cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run(
        [str(LINT_IMPORTS), "--config", str(cwd / "pyproject.toml"), "--no-cache"],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_the_tree_keeps_its_layers() -> None:
    result = _lint(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_deliberate_upward_import_breaks_the_contract(tmp_path: Path) -> None:
    for package in ("hil_bench", "drivers", "robots"):
        shutil.copytree(
            ROOT / package,
            tmp_path / package,
            ignore=shutil.ignore_patterns("__pycache__", "*.urdf", "*.obj"),
        )
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    plant = tmp_path / "hil_bench" / "plant" / "plant.py"
    plant.write_text(plant.read_text() + "\nimport hil_bench.runner  # upward, on purpose\n")
    result = _lint(tmp_path)
    assert result.returncode != 0
    assert "hil_bench.plant.plant -> hil_bench.runner" in result.stdout
