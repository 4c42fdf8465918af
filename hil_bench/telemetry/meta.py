"""The run's JSON sidecar, ``meta.json``: scenario, seed, mode, versions.

The file sits beside the run log. It is written atomically (a temporary file
then :func:`os.replace`), with sorted keys, so two runs with the same metadata
give identical files. Values must be JSON-ready; :class:`pathlib.Path`, numpy
scalars and arrays, tuples and sets are converted.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Final

import numpy as np

from hil_bench.errors import ConfigError, ProtocolError

__all__ = ["META_FILENAME", "collect_versions", "read_run_meta", "write_run_meta"]

#: File name of the sidecar inside a run's output folder.
META_FILENAME: Final = "meta.json"

_DEFAULT_PACKAGES: Final = (
    "hil-bench",
    "numpy",
    "pybullet",
    "opencv-python-headless",
    "python-can",
    "pydantic",
    "pillow",
)


def _to_json(value: object) -> Any:
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    raise ConfigError(f"run meta value {value!r}: type {type(value).__name__} is not JSON-ready")


def write_run_meta(run_dir: str | os.PathLike[str], meta: Mapping[str, object]) -> Path:
    """Write ``meta`` as ``run_dir/meta.json`` and return the file's path.

    ``run_dir`` is created if missing. A value that cannot be made JSON raises
    :class:`ConfigError` naming it; the file is then not touched.
    Typical keys: ``scenario``, ``seed``, ``mode`` (``"lockstep"``/``"realtime"``),
    ``driver``, ``period_s``, ``started_utc``, ``versions`` (see :func:`collect_versions`).
    """
    folder = Path(run_dir)
    folder.mkdir(parents=True, exist_ok=True)
    text = json.dumps(dict(meta), indent=2, sort_keys=True, default=_to_json, allow_nan=True)
    path = folder / META_FILENAME
    tmp = folder / (META_FILENAME + ".tmp")
    with open(tmp, "w", encoding="utf-8") as file:
        file.write(text + "\n")
        file.flush()
        os.fsync(file.fileno())
    os.replace(tmp, path)
    return path


def read_run_meta(run_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Read ``run_dir/meta.json``; :class:`ProtocolError` if it is not a JSON object."""
    path = Path(run_dir) / META_FILENAME
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ProtocolError(f"run meta {path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ProtocolError(f"run meta {path}: top level is {type(data).__name__}, not an object")
    return data


def collect_versions(packages: Iterable[str] = _DEFAULT_PACKAGES) -> dict[str, str]:
    """Installed versions of ``packages`` plus ``python`` and ``platform``.

    Uses package metadata only (nothing is imported); a package that is not
    installed is reported as ``"not installed"``.
    """
    versions = {"python": platform.python_version(), "platform": platform.platform()}
    for name in packages:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions
