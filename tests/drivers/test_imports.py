"""Every driver package imports on its own, first, in a fresh interpreter (no import cycles)."""

import subprocess
import sys

import pytest


@pytest.mark.parametrize(
    "module",
    [
        "drivers.camera",
        "drivers.socket",
        "drivers.can",
        "drivers.sim",
        "drivers.wrappers",
        "drivers.tcp",
    ],
)
def test_a_driver_package_imports_first_in_a_fresh_interpreter(module: str) -> None:
    done = subprocess.run(
        [sys.executable, "-c", f"import {module}"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_wrappers_do_not_import_the_scenarios() -> None:
    """Drivers sit below the scenarios: the runner maps ``[faults]`` onto the wrappers."""
    code = "import sys, drivers.wrappers; print('hil_bench.scenarios' in sys.modules)"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "False"
