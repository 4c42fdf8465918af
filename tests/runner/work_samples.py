"""Works for ``tests/runner/test_work_process.py``, importable by the child process."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hil_bench.errors import ConfigError
from hil_bench.runner.work_process import WorkResult


class LineWork:
    """Appends each call's text as a line to ``path``; its close writes ``closed``."""

    def __init__(self, path: str) -> None:
        if not Path(path).parent.is_dir():
            raise ConfigError(f"{path}: its folder does not exist")
        self._path = Path(path)
        self._lines = 0

    def _write(self, text: str) -> None:
        with self._path.open("a") as out:
            out.write(text + "\n")

    def record(self, text: str) -> None:
        """One line (and a print to stdout, which must not reach the replies)."""
        print("noise on the child's stdout")
        self._write(text)
        self._lines += 1

    def fail(self) -> None:
        """A call that raises."""
        raise ValueError("a bad batch")

    def die(self) -> None:
        """The child is killed."""
        os.kill(os.getpid(), signal.SIGKILL)

    def signal(self, name: str) -> None:
        """The child gets the signal ``name`` (as a terminal's or service's group does)."""
        os.kill(os.getpid(), getattr(signal, name))

    def array(self, values: npt.NDArray[np.uint8]) -> None:
        """One line: the array's shape, sum and whether it can be written."""
        self._write(f"{values.shape} {int(values.sum())} {values.flags.writeable}")

    def close(self, failure: str | None, last: str = "closed") -> WorkResult:
        self._write(last)
        return WorkResult(failure, {"lines": self._lines})


class NiceWork:
    """Says the child's niceness and its thread's (as ``close``'s counts)."""

    def __init__(self) -> None:
        self._niceness = os.getpriority(os.PRIO_PROCESS, 0)

    def close(self, failure: str | None) -> WorkResult:
        return WorkResult(failure, {"niceness": self._niceness})
