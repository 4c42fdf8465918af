"""Run folders that never mix: each run writes into a folder no other run has.

A default folder (``runs/NAME/YYYYmmdd-HHMMSS``) is created exclusively: when
another run took that name in the same second, this one gets ``...-2``, ``-3``, and
so on (``mkdir`` without ``exist_ok`` is atomic, so two processes never share one).
A folder the user names is created if need be, and refused if it already holds a
run log. A folder that cannot be created is a one-line :class:`ConfigError`.
"""

from __future__ import annotations

import time
from pathlib import Path

from hil_bench.errors import ConfigError
from hil_bench.telemetry import RUN_LOG_FILENAME

__all__ = ["claim_run_dir", "new_run_dir"]

_MAX_SUFFIX = 10_000


def new_run_dir(parent: str | Path, now: float | None = None) -> Path:
    """Create and return ``parent/YYYYmmdd-HHMMSS`` (or ``-2``, ``-3``, ...) exclusively."""
    base = Path(parent)
    stem = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    try:
        base.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the run folder {base}: {exc.strerror or exc}") from None
    for n in range(1, _MAX_SUFFIX):
        path = base / (stem if n == 1 else f"{stem}-{n}")
        try:
            path.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise ConfigError(
                f"cannot create the run folder {path}: {exc.strerror or exc}"
            ) from None
        return path
    raise ConfigError(f"{base}: {_MAX_SUFFIX} runs started in the same second")


def claim_run_dir(path: str | Path) -> Path:
    """Create ``path`` (and its parents) for a run; refuse one that holds a run already."""
    out = Path(path)
    if (out / RUN_LOG_FILENAME).exists():
        raise ConfigError(
            f"{out} already holds a run ({RUN_LOG_FILENAME}); choose another --out folder"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the run folder {out}: {exc.strerror or exc}") from None
    if not out.is_dir():
        raise ConfigError(f"{out} is not a folder")
    return out
