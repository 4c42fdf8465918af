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
import importlib
import logging
import os
import re
from collections.abc import Iterator
from concurrent.futures import CancelledError, Executor, ProcessPoolExecutor
from importlib import metadata
from typing import Any

from hil_bench.errors import ConfigError, LinkError

__all__ = [
    "CHECKED_PACKAGES",
    "DASK_WORKER_CONFIG",
    "local_pool",
    "local_versions",
    "open_executor",
    "parse_executor",
    "warm",
]

#: the packages whose versions must match between the client and every worker
CHECKED_PACKAGES = ("hil-bench", "numpy", "pybullet", "pydantic", "opencv-python-headless")
_INSTALL = 'pip install -e ".[cluster]"'
_LOCAL = re.compile(r"^local(?::(\d+))?$")
_DASK_LOCAL = re.compile(r"^dask-local:(\d+)$")
_DASK = re.compile(r"^dask://([^:/\s]+):(\d+)$")
#: what a run imports, loaded once per worker before the first point (see :func:`warm`)
_RUN_MODULES = ("hil_bench.runner", "hil_bench.telemetry.timing_report")
#: a LocalCluster's processes run without Dask's statistical profiler (it samples the
#: task thread's stack every 10 ms, which cost 13-17 % of a point's time here), with
#: its monitors woken less often (the event loop's health tick every 1 s, not 20 ms;
#: the memory monitor every 1 s, not 100 ms; the system monitor every 5 s, not
#: 0.5 s: each wake-up takes the GIL from the task or a core from the workers, the
#: three together about 7 % of a 2-worker sweep's time here), and with glibc's malloc
#: left as it is: Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in its workers'
#: environment, which also stops glibc raising its mmap threshold, so every array
#: over 128 KiB is mapped and unmapped afresh; that cost a point 16 ms of system time
#: (docs/scaling.md). Workers started by hand read the same settings from
#: ``examples/dask-worker.yaml``.
DASK_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
}
#: how long a client waits for a running scheduler's first worker to join
WORKER_WAIT_S = 30.0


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


#: the loggers Dask gives their own handlers (distributed.yaml's ``logging``)
_DASK_LOGGERS = ("distributed", "distributed.client", "tornado", "tornado.application")


class _DaskLogLines(logging.Filter):
    """Dask's client logs in one line: a closed connection's tracebacks (which the command
    reports itself, once) are dropped; any other record keeps its message and loses its
    traceback."""

    def filter(self, record: logging.LogRecord) -> bool:
        from distributed.comm.core import CommClosedError

        if record.exc_info and record.exc_info[1] is not None:
            if isinstance(record.exc_info[1], CommClosedError | CancelledError):
                return False
            record.exc_info = record.exc_text = None
            record.stack_info = None
        return bool(record.getMessage().strip())


@contextlib.contextmanager
def _dask_logs_in_one_line() -> Iterator[None]:
    handlers = {h for name in _DASK_LOGGERS for h in logging.getLogger(name).handlers}
    one_line = _DaskLogLines()
    for handler in handlers:
        handler.addFilter(one_line)
    try:
        yield
    finally:
        for handler in handlers:
            handler.removeFilter(one_line)


def warm() -> None:
    """Import what a run needs, so a worker's first point does not pay for it (a local
    pool's workers are forked from a warmed client and inherit it)."""
    for name in _RUN_MODULES:
        importlib.import_module(name)


def local_pool(workers: int | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` (default: the cores), forked from this process once
    it has imported what a run needs (:func:`warm`)."""
    warm()  # (forked workers inherit it; spawned or forkserver ones warm themselves)
    return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, initializer=warm)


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
        with local_pool(value or jobs) as pool:
            yield pool
        return
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ConfigError(
            f"--executor {spec}: Dask's distributed is not installed: {_INSTALL}"
        ) from None
    with _dask_logs_in_one_line():
        yield from _open_dask(kind, value, spec)


_MAIN_GUARD = (
    "a script that opens dask-local must keep its code under "
    'if __name__ == "__main__": (the workers are spawned, and each imports the script)'
)


def _refuse_in_a_starting_worker(spec: str | None) -> None:
    """End a worker process that is importing a script without a main guard, which
    would open a cluster of its own: one line and exit 2, where Dask would print the
    tracebacks of every process it tried to start."""
    import multiprocessing
    import sys

    # (multiprocessing marks a spawned child "inheriting" while it imports the parent's
    # main script; its own check, which Dask would hit, raises a long RuntimeError)
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        print(f"hil-bench: error: --executor {spec}: opened by a worker process as it "
              f"started; {_MAIN_GUARD}", file=sys.stderr)  # fmt: skip
        raise SystemExit(2)


def _ready(client: Any) -> None:
    """Refuse workers of other versions, then have each import what a run needs."""
    check_versions(client)
    client.run(warm)


def _open_dask(kind: str, value: Any, spec: str | None) -> Iterator[Executor]:
    import dask
    from distributed import Client, LocalCluster
    from distributed.comm.core import CommClosedError

    if kind == "dask-local":
        _refuse_in_a_starting_worker(spec)
        try:
            with dask.config.set(DASK_WORKER_CONFIG):  # (the nannies pass it to their workers)
                cluster = LocalCluster(  # type: ignore[no-untyped-call]
                    n_workers=value,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                )
        except RuntimeError as exc:  # ("Nanny failed to start.")
            raise ConfigError(f"--executor {spec}: its worker processes did not start ({exc}); "
                              f"{_MAIN_GUARD}") from None  # fmt: skip
        with cluster, Client(cluster) as client:  # type: ignore[no-untyped-call]
            _ready(client)
            yield client.get_executor()
        return
    try:
        client = Client(value, timeout=10)  # type: ignore[no-untyped-call]
    except OSError as exc:
        raise ConfigError(f"--executor {spec}: no Dask scheduler there: {exc}") from None
    with client:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            _ready(client)
        except TimeoutError:
            raise ConfigError(
                f"--executor {spec}: no worker joined the scheduler in {WORKER_WAIT_S:g} s: "
                f"start one with dask worker {value} --nthreads 1"
            ) from None
        except (OSError, CommClosedError, CancelledError) as exc:  # lost before anything ran
            raise LinkError(f"the Dask scheduler at {value} was lost: {exc}") from None
        try:
            yield client.get_executor()  # type: ignore[no-untyped-call]
        except (CancelledError, LinkError) as exc:  # its futures dropped: was it the scheduler?
            detail = f": {exc}" if str(exc) else ""
            if client.status == "running":  # (something else cancelled a task)
                raise LinkError(f"the Dask executor dropped its work{detail}") from None
            raise LinkError(f"the Dask scheduler at {value} was lost{detail}") from None
