"""--executor: a local pool or Dask, the same results; sweeps that survive and resume."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from pathlib import Path
from typing import Any, TypeVar

import pytest

from hil_bench.cli import main
from hil_bench.errors import ConfigError
from hil_bench.executors import open_executor, parse_executor
from hil_bench.sweep import RESULTS_FILENAME, parse_vary, read_results, report_sweep, run_sweep
from tests.test_sweep import InlineExecutor

T = TypeVar("T")
SHORT = ("run.duration_s=0.2", "expect={}")
AXES = [parse_vary("latency=0,1,2"), parse_vary("seed=1,2")]


def _table(out: Path) -> list[dict[str, str]]:
    with (out / RESULTS_FILENAME).open(newline="") as handle:
        rows = sorted(csv.DictReader(handle), key=lambda r: int(r["point"]))
    for row in rows:
        row.pop("out_dir")  # each sweep's own folder
    return rows


@pytest.mark.parametrize(
    ("spec", "parsed"),
    [
        (None, ("local", None)),
        ("local:3", ("local", 3)),
        ("dask-local:2", ("dask-local", 2)),
        ("dask://10.0.0.5:8786", ("dask", "tcp://10.0.0.5:8786")),
    ],
)
def test_the_executor_forms_parse(spec: str | None, parsed: tuple[str, Any]) -> None:
    assert parse_executor(spec) == parsed


@pytest.mark.parametrize("spec", ["ray:2", "local:0", "dask://host", "dask://h:99999"])
def test_a_bad_executor_is_refused_with_the_accepted_forms(spec: str) -> None:
    with pytest.raises(ConfigError, match="--executor"):
        parse_executor(spec)


def test_a_dask_executor_without_distributed_names_the_install_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    with (
        pytest.raises(ConfigError, match=r'pip install -e "\.\[cluster\]"'),
        open_executor("dask-local:1"),
    ):
        pass


def test_the_same_sweep_on_a_local_pool_and_on_dask_gives_the_same_table(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    for spec in ("local:2", "dask-local:2"):
        with open_executor(spec) as executor:
            run_sweep(
                "paper-static", AXES, tmp_path / spec, overrides=SHORT, executor=executor,
                progress=False,
            )  # fmt: skip
    assert _table(tmp_path / "local:2") == _table(tmp_path / "dask-local:2")
    assert len(_table(tmp_path / "local:2")) == 6


def test_a_worker_with_another_version_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("distributed")
    import hil_bench.executors as executors

    # the client is another hil-bench than its workers (which report the real one)
    patched = {**executors.local_versions(), "hil-bench": "9.9.9"}
    monkeypatch.setattr(executors, "client_versions", lambda: patched)
    refused = pytest.raises(ConfigError, match=r"has hil-bench 0\.1\.0, this client 9\.9\.9")
    with refused, open_executor("dask-local:1"):
        pass


def _worker_config() -> dict[str, Any]:
    import dask

    from hil_bench.executors import DASK_WORKER_CONFIG

    return {key: dask.config.get(key) for key in DASK_WORKER_CONFIG}


def _malloc_trim_threshold() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_dask_local_workers_run_without_the_profiler_with_quiet_monitors_and_plain_malloc(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    pytest.importorskip("distributed")
    from hil_bench.executors import DASK_WORKER_CONFIG

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with open_executor("dask-local:1") as executor:
        seen = executor.submit(_worker_config).result(timeout=30)
        trim = executor.submit(_malloc_trim_threshold).result(timeout=30)
    assert seen == DASK_WORKER_CONFIG
    assert trim is None  # (Dask's nanny would set 65536, fixing glibc's mmap threshold)
    assert "MALLOC_TRIM_THRESHOLD_" not in os.environ  # (nor leaked into this process)


class _KilledAfter(InlineExecutor):
    """Runs ``n`` points, then the sweep is killed (Ctrl-C on the next)."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        if len(self.calls) >= self.n:
            self.calls.append(args)
            future: Future[T] = Future()
            future.set_exception(KeyboardInterrupt())
            return future
        return super().submit(fn, *args, **kwargs)


def test_a_killed_sweep_resumed_ends_with_the_clean_table_rerunning_only_the_rest(
    tmp_path: Path,
) -> None:
    run_sweep("paper-static", AXES, tmp_path / "clean", overrides=SHORT,
              executor=InlineExecutor(), progress=False)  # fmt: skip
    killed = tmp_path / "killed"
    with pytest.raises(KeyboardInterrupt):
        run_sweep("paper-static", AXES, killed, overrides=SHORT, executor=_KilledAfter(2),
                  progress=False)  # fmt: skip
    assert len(read_results(killed)[1]) == 2  # each finished point was written at once
    again = InlineExecutor()
    run_sweep("paper-static", AXES, killed, overrides=SHORT, executor=again, progress=False,
              resume=True)  # fmt: skip
    assert len(again.calls) == 4  # only the points not done
    assert _table(killed) == _table(tmp_path / "clean")
    with pytest.raises(ConfigError, match="resume it with the same command"):
        run_sweep("paper-static", [parse_vary("latency=0,5")], killed, overrides=SHORT,
                  executor=InlineExecutor(), progress=False, resume=True)  # fmt: skip


def test_a_point_that_raises_is_recorded_as_failed_and_the_sweep_goes_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import hil_bench.sweep as sweep

    real = sweep.run_point

    def flaky(scenario: str, overrides: list[str], out_dir: str) -> dict[str, Any]:
        if out_dir.endswith("point-001"):
            raise RuntimeError("the plant fell over")
        return real(scenario, overrides, out_dir)

    monkeypatch.setattr(sweep, "run_point", flaky)
    rows = run_sweep("paper-static", [parse_vary("latency=0,1,2")], tmp_path, overrides=SHORT,
                     executor=InlineExecutor(), progress=False)  # fmt: skip
    assert len(rows) == 2
    _, table = read_results(tmp_path)
    failed = [r for r in table if r["status"] == "failed"]
    assert [r["point"] for r in failed] == [1]
    assert failed[0]["error"].startswith("RuntimeError: the plant fell over at test_executors.py")


def test_the_report_is_rebuilt_from_the_results_table_alone(tmp_path: Path) -> None:
    run_sweep("paper-static", [parse_vary("latency=0,1")], tmp_path, overrides=SHORT,
              executor=InlineExecutor(), progress=False)  # fmt: skip
    first = (tmp_path / "sweep.csv").read_text()
    (tmp_path / "sweep.csv").unlink()
    (tmp_path / "sweep.png").unlink()
    assert main(["sweep", "--report", str(tmp_path)]) == 0
    assert (tmp_path / "sweep.csv").read_text() == first
    assert (tmp_path / "sweep.png").stat().st_size > 0
    assert len(report_sweep(tmp_path)) == 2


def test_compare_and_test_take_the_executor_option(tmp_path: Path) -> None:
    out = str(tmp_path / "c")
    code = main(["compare", "--controllers", "adrc", "--cases", "static", "--seeds", "1",
                 "--executor", "local:1", "--out", out, "--no-progress"])  # fmt: skip
    assert code == 0
    code = main(["test", "--executor", "local:1", "--out", str(tmp_path / "t"), "--no-progress"])
    assert code == 0


_KILL_AXES = [parse_vary("latency=0,1,2,3"), parse_vary("seed=1,2")]
_KILL_OVERRIDES = ("run.duration_s=1.0", "expect={}")


def _kill_a_worker_during(out: Path, executor: Any, worker_pid: Callable[[], int | None]) -> None:
    """Run the kill sweep into ``out`` on ``executor`` (None: its own local pool of 2) in
    a thread, SIGKILL ``worker_pid()`` once a point is done, and check it finished."""
    import os
    import signal
    import threading
    import time

    errors: list[BaseException] = []

    def sweep() -> None:
        try:
            run_sweep("paper-static", _KILL_AXES, out, overrides=_KILL_OVERRIDES, jobs=2,
                      executor=executor, progress=False)  # fmt: skip
        except BaseException as exc:  # reported below
            errors.append(exc)

    thread = threading.Thread(target=sweep)
    thread.start()
    deadline = time.monotonic() + 60
    killed = False
    while thread.is_alive() and time.monotonic() < deadline and not killed:
        table = out / RESULTS_FILENAME
        if table.exists() and len(table.read_text().splitlines()) >= 2:  # a point done
            pid = worker_pid()
            if pid is not None:
                os.kill(pid, signal.SIGKILL)
                killed = True
        time.sleep(0.01)
    thread.join(120)
    assert killed
    assert not errors, errors


def _clean_kill_sweep(out: Path) -> None:
    run_sweep("paper-static", _KILL_AXES, out, overrides=_KILL_OVERRIDES,
              executor=InlineExecutor(), progress=False)  # fmt: skip


def test_a_worker_killed_during_a_sweep_does_not_change_the_table(tmp_path: Path) -> None:
    import multiprocessing

    def a_pool_worker() -> int | None:
        workers = multiprocessing.active_children()
        return workers[0].pid if workers else None

    _clean_kill_sweep(tmp_path / "clean")
    _kill_a_worker_during(tmp_path / "killed", None, a_pool_worker)
    assert _table(tmp_path / "killed") == _table(tmp_path / "clean")


def test_a_dask_worker_killed_during_a_sweep_does_not_change_the_table(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    import os

    from distributed import Client, LocalCluster

    _clean_kill_sweep(tmp_path / "clean")
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                           dashboard_address=None)  # fmt: skip
    with cluster, Client(cluster) as client:
        pid = next(iter(client.run(os.getpid).values()))
        # the nanny starts another worker; Dask reruns the lost point there
        _kill_a_worker_during(tmp_path / "killed", client.get_executor(), lambda: pid)
    assert _table(tmp_path / "killed") == _table(tmp_path / "clean")


def _listening(port: int) -> bool:
    import socket

    with socket.socket() as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


_QUIET: dict[str, Any] = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}


@pytest.fixture
def dask_scheduler() -> Iterator[tuple[int, subprocess.Popen[bytes]]]:
    """A ``dask scheduler`` on a free loopback port, no worker: (port, its process)."""
    pytest.importorskip("distributed")
    import socket

    with socket.create_server(("127.0.0.1", 0)) as probe:
        port = probe.getsockname()[1]
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                                  "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], **_QUIET)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not _listening(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _listening(port), f"the dask scheduler did not listen on {port} in 60 s"
        yield port, scheduler
    finally:
        scheduler.kill()
        scheduler.wait()


def test_a_scheduler_no_worker_joins_is_refused_naming_the_worker_command(
    dask_scheduler: tuple[int, subprocess.Popen[bytes]], monkeypatch: pytest.MonkeyPatch
) -> None:
    import hil_bench.executors as executors

    port, _ = dask_scheduler
    monkeypatch.setattr(executors, "WORKER_WAIT_S", 0.5)
    refused = pytest.raises(
        ConfigError, match=r"no worker joined .* 0\.5 s: start one with dask worker tcp://"
    )
    with refused, open_executor(f"dask://127.0.0.1:{port}"):
        pass


def test_a_lost_scheduler_stops_the_sweep_with_a_message_and_resume_finishes_it(
    tmp_path: Path, dask_scheduler: tuple[int, subprocess.Popen[bytes]]
) -> None:
    import os
    import signal

    port, scheduler = dask_scheduler
    overrides = ("run.duration_s=2.0", "expect={}")
    run_sweep("paper-static", [parse_vary("seed=1,2,3,4,5,6")], tmp_path / "clean",
              overrides=overrides, executor=InlineExecutor(), progress=False)  # fmt: skip
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                               f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                               "--no-dashboard", "--no-nanny"], **_QUIET)  # fmt: skip
    try:
        out = tmp_path / "lost"
        sweep = subprocess.Popen(
            [sys.executable, "-m", "hil_bench.cli", "sweep", "paper-static", "--vary",
             "seed=1,2,3,4,5,6", *(x for o in overrides for x in ("--set", o)),
             "--executor", f"dask://127.0.0.1:{port}", "--out", str(out), "--no-progress"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        table, deadline, killed = out / RESULTS_FILENAME, time.monotonic() + 60, False
        while sweep.poll() is None and time.monotonic() < deadline:
            if table.exists() and len(table.read_text().splitlines()) >= 2:  # a point done
                os.kill(scheduler.pid, signal.SIGKILL)
                killed = True
                break
            time.sleep(0.01)
        _, stderr = sweep.communicate(timeout=60)
        assert killed, f"no point finished before the sweep ended or 60 s passed: {stderr}"
    finally:
        worker.kill()
        worker.wait()
    # (Dask may log, in one line, that it tried to reconnect first)
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines()[-1:] == [
        f"hil-bench: error: the Dask scheduler at tcp://127.0.0.1:{port} was lost: sweep: the "
        f"executor dropped the points not done ({len(read_results(out)[1])} of 6 done, in "
        f"{table}); --resume {out}"
    ]
    assert sweep.returncode == 2
    assert 1 <= len(read_results(out)[1]) < 6
    assert main(["sweep", "--resume", str(out), "--executor", "local:1", "--no-progress"]) == 0
    assert _table(out) == _table(tmp_path / "clean")


def test_the_shipped_dask_worker_config_file_holds_what_dask_local_applies() -> None:
    yaml = pytest.importorskip("yaml")
    from hil_bench.executors import DASK_WORKER_CONFIG

    root = Path(__file__).resolve().parents[1]
    shipped = yaml.safe_load((root / "examples" / "dask-worker.yaml").read_text())

    def flat(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, value in tree.items():
            if isinstance(value, dict):
                out.update(flat(value, f"{prefix}{key}."))
            else:
                out[f"{prefix}{key}"] = value
        return out

    assert flat(shipped) == DASK_WORKER_CONFIG


def test_a_script_without_a_main_guard_is_told_what_to_do_in_one_line(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    script = tmp_path / "no_guard.py"
    script.write_text(
        "from hil_bench.executors import open_executor\n"
        "with open_executor('dask-local:1') as executor:\n"
        "    print(executor.submit(sum, [1, 2]).result())\n",
        encoding="utf-8",
    )
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path, timeout=120
    )
    assert done.returncode != 0
    worker_line, *_ = [line for line in done.stderr.splitlines() if line.startswith("hil-bench:")]
    assert "opened by a worker process as it started" in worker_line
    assert 'if __name__ == "__main__":' in worker_line
    assert "ConfigError: --executor dask-local:1: its worker processes did not start" in done.stderr
    assert "_check_not_importing_main" not in done.stderr  # (not multiprocessing's own)
    assert "Failed to start process" not in done.stderr  # (nor Dask's tracebacks)
    assert done.stderr.count("Traceback") <= 1  # (the script's own uncaught error only)
