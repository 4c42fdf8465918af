"""Where the runs of a sweep, a comparison or a suite go: ``--executor``.

* ``local`` or ``local:N`` -- a process pool of N workers on this machine (default:
  the cores);
* ``dask-local:N`` -- a ``distributed.LocalCluster`` of N single-threaded worker
  processes on 127.0.0.1, for the command's lifetime;
* ``dask://HOST:PORT`` -- a running Dask scheduler (``dask scheduler``, docs/scaling.md).

Dask's ``distributed`` is the optional ``cluster`` extra; without it a dask executor
is refused with the install command. A client checks, before anything runs, that
every worker has the same hil-bench version and the same versions of the packages a
run's numbers depend on (:data:`CHECKED_PACKAGES`), and refuses a mismatch naming the
worker, the package and both versions. Only lockstep runs go to an executor.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from importlib import metadata
from typing import Any

from hil_bench.errors import ConfigError

__all__ = ["CHECKED_PACKAGES", "local_versions", "open_executor", "parse_executor"]

#: the packages whose versions must match between the client and every worker
CHECKED_PACKAGES = ("hil-bench", "numpy", "pybullet", "pydantic", "opencv-python-headless")
_INSTALL = 'pip install -e ".[cluster]"'
_LOCAL = re.compile(r"^local(?::(\d+))?$")
_DASK_LOCAL = re.compile(r"^dask-local:(\d+)$")
_DASK = re.compile(r"^dask://([^:/\s]+):(\d+)$")


def parse_executor(spec: str | None) -> tuple[str, Any]:
    """``--executor`` text -> ``("local", N or None)``, ``("dask-local", N)`` or
    ``("dask", "tcp://HOST:PORT")``; refuses anything else with the accepted forms."""
    text = (spec or "local").strip()
    if match := _LOCAL.match(text):
        workers = int(match.group(1)) if match.group(1) else None
        if workers == 0:
            raise ConfigError("--executor local:0: needs at least one worker")
        return "local", workers
    if match := _DASK_LOCAL.match(text):
        workers = int(match.group(1))
        if workers < 1:
            raise ConfigError(f"--executor {text}: needs at least one worker")
        return "dask-local", workers
    if match := _DASK.match(text):
        port = int(match.group(2))
        if not 0 < port < 65536:
            raise ConfigError(f"--executor {text}: port {port} is not 1-65535")
        return "dask", f"tcp://{match.group(1)}:{port}"
    raise ConfigError(f"--executor {text!r}: expected local[:N], dask-local:N or dask://HOST:PORT")


def local_versions() -> dict[str, str]:
    """This interpreter's versions of :data:`CHECKED_PACKAGES` (``"missing"`` if absent)."""
    versions = {}
    for name in CHECKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "missing"
    return versions


def client_versions() -> dict[str, str]:
    """The versions the client holds the workers to (its own)."""
    return local_versions()


def check_versions(client: Any) -> None:
    """Refuse workers whose versions differ from the client's (ConfigError)."""
    mine = client_versions()
    theirs: dict[str, dict[str, str]] = client.run(local_versions)
    if not theirs:
        raise ConfigError("the Dask cluster has no workers")
    for worker, versions in sorted(theirs.items()):
        for name, version in mine.items():
            if versions.get(name) != version:
                raise ConfigError(
                    f"Dask worker {worker} has {name} {versions.get(name)}, this client "
                    f"{version}: every worker needs the same versions (docs/scaling.md)"
                )


@contextlib.contextmanager
def open_executor(spec: str | None, jobs: int | None = None) -> Iterator[Executor]:
    """The executor ``spec`` names, for the ``with`` block's lifetime (``jobs`` is the
    default pool size of ``local``)."""
    kind, value = parse_executor(spec)
    if kind == "local":
        with ProcessPoolExecutor(max_workers=value or jobs or os.cpu_count() or 1) as pool:
            yield pool
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            f"--executor {spec}: Dask's distributed is not installed: {_INSTALL}"
        ) from None
    if kind == "dask-local":
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=value,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
        )
        with cluster, Client(cluster) as client:  # type: ignore[no-untyped-call]
            check_versions(client)
            yield client.get_executor()
        return
    try:
        client = Client(value, timeout=10)  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise ConfigError(f"--executor {spec}: no Dask scheduler there: {exc}") from None
    with client:
        check_versions(client)
        yield client.get_executor()  # type: ignore[no-untyped-call]
