"""What a run loads at start-up: only what its driver and observation mode need."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _modules_loaded(tmp_path: Path, *options: str) -> set[str]:
    """Which of cv2, PIL (the figures), rerun, can a lockstep paper-static run loaded."""
    code = (
        "import sys; from hil_bench.cli import main; "
        f"code = main(['run', 'paper-static', '--lockstep', *{list(options)!r}, "
        "'--set', 'run.duration_s=0.2', '--set', 'expect={}', '--no-figures', "
        f"'--no-progress', '--out', {str(tmp_path / 'run')!r}]); "
        "heavy = ('cv2', 'PIL', 'rerun', 'can'); "
        "print('loaded:', *(m for m in heavy if m in sys.modules)); "
        "sys.exit(code)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert done.returncode == 0, done.stderr
    line = next(t for t in reversed(done.stdout.splitlines()) if t.startswith("loaded:"))
    return set(line.split()[1:])


def test_an_analytic_sim_run_loads_no_opencv_no_plots_no_viewer(tmp_path: Path) -> None:
    assert _modules_loaded(tmp_path, "--analytic") == set()


def test_a_run_that_draws_frames_loads_opencv(tmp_path: Path) -> None:
    # (run_scenario loads it before the driver enables the robot, not in the first tick)
    assert "cv2" in _modules_loaded(tmp_path, "--render")
