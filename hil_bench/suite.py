"""``hil-bench test``: a suite of scenarios run as test cases, with JUnit XML and Markdown.

A suite is scenario files or folders of them (every ``*.toml`` below a folder,
sorted), or, by default, the shipped suite: the paper scenarios and the cases that
must fail in a known way (``hil_bench/scenarios/suite/``). Each scenario is run
once per seed and driver of its ``[suite]`` table (or of ``--seeds`` /
``--drivers``); each run is one test case, named ``NAME[seed=S,driver=D]``, which
passes when the run's exit status is 0: it completed (or the supervisor stopped it
for the reason its ``[expect] stop_reason`` names) and every expectation held.

The cases run in parallel on a process pool (``jobs``; 1 runs them here, in order),
each in its own folder under ``out``; ``results.md`` and, with ``junit``, a JUnit XML
report (``junitparser``) are written as soon as the suite ends: the report holds
one ``<testcase>`` per run, its failure message, and its summary numbers as
properties. Ctrl-C cancels the cases not yet started and writes the reports of
those done.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import json
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError, HilBenchError
from hil_bench.executors import local_pool
from hil_bench.scenarios import load_scenario

__all__ = ["CaseResult", "SuiteCase", "collect_cases", "run_suite", "shipped_suite"]

SUITE_DIR = Path(__file__).resolve().parent / "scenarios" / "suite"
_SUMMARY_PROPERTIES = (
    "samples",
    "samples_to_threshold",
    "samples_to_settle",
    "final_error_px",
    "rms_error_tail_px",
    "peak_control_mm_s",
    "period_p99_us",
    "overruns",
)


@dataclass(frozen=True, slots=True)
class SuiteCase:
    """One run of the suite: a scenario file with a seed and a driver."""

    path: Path
    name: str
    seed: int
    driver: str

    @property
    def case_id(self) -> str:
        """``paper-static[seed=1,driver=sim]``."""
        return f"{self.name}[seed={self.seed},driver={self.driver}]"

    @property
    def folder(self) -> str:
        """A file-system-safe folder name for the case's run."""
        return re.sub(r"[^A-Za-z0-9_.=-]+", "_", f"{self.name}-seed{self.seed}-{self.driver}")


@dataclass
class CaseResult:
    """What one case did."""

    case: SuiteCase
    exit_code: int
    reason: str
    message: str
    wall_s: float
    summary: dict[str, Any] = field(default_factory=dict)
    verdicts: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """The run's exit status was 0."""
        return self.exit_code == 0


def shipped_suite() -> list[Path]:
    """The shipped suite: the three paper scenarios and the known-failure cases."""
    shipped = Path(__file__).resolve().parent / "scenarios" / "shipped"
    return [*sorted(shipped.glob("paper-*.toml")), *sorted(SUITE_DIR.glob("*.toml"))]


def _files(paths: Iterable[str | Path]) -> list[Path]:
    found: list[Path] = []
    for item in paths:
        path = Path(item)
        if path.is_dir():
            files = sorted(path.rglob("*.toml"))
            if not files:
                raise ConfigError(f"test suite {path}: no scenario files (*.toml) in it")
            found.extend(files)
        elif path.is_file():
            found.append(path)
        else:
            _, resolved = load_scenario(str(item))  # a shipped name, or a clear error
            found.append(resolved)
    return found


def collect_cases(
    paths: Sequence[str | Path] = (),
    *,
    seeds: Sequence[int] = (),
    drivers: Sequence[str] = (),
) -> list[SuiteCase]:
    """The cases of a suite; every scenario is validated here, before anything runs.

    Args:
        paths: scenario files, folders of them, or shipped names (empty: the shipped suite).
        seeds: run every scenario with each of these seeds (empty: its ``[suite]`` or
            its ``run.seed``).
        drivers: the same for the driver (empty: its ``[suite]`` or its ``run.driver``).
    """
    cases: list[SuiteCase] = []
    for path in _files(paths) if paths else shipped_suite():
        scenario, resolved = load_scenario(path)
        suite = scenario.suite
        for seed in seeds or suite.seeds or [scenario.run.seed]:
            for driver in drivers or suite.drivers or [scenario.run.driver]:
                cases.append(SuiteCase(resolved, scenario.name, int(seed), driver))
    ids = [c.case_id for c in cases]
    duplicates = sorted({i for i in ids if ids.count(i) > 1})
    if duplicates:
        raise ConfigError(f"test suite: the same case twice: {', '.join(duplicates)}")
    return cases


def run_case(case: SuiteCase, out: Path) -> CaseResult:
    """Run one case into ``out / case.folder`` (no figures); never raises for the run."""
    from hil_bench.runner import run_scenario

    overrides = [f"run.seed={case.seed}", f"run.driver={json.dumps(case.driver)}"]
    try:
        scenario, path = load_scenario(case.path, overrides)
        result = run_scenario(scenario, out / case.folder, base_dir=path.parent, figures=False)
    except HilBenchError as exc:
        return CaseResult(case, 2, "error", f"{type(exc).__name__}: {exc}", math.nan)
    from hil_bench.telemetry import summary_to_dict

    failed = [v.line() for v in result.verdicts if not v.passed]
    if result.stop is not None and result.exit_code != 0:
        message = f"stopped by the supervisor: {result.stop.reason}: {result.stop.message}"
    elif failed:
        message = "; ".join(failed)
    elif result.exit_code != 0:
        message = f"ended by {result.reason}"
    else:
        message = ""
    return CaseResult(
        case,
        result.exit_code,
        result.reason,
        message,
        result.wall_s,
        summary_to_dict(result.summary),
        [v.line() for v in result.verdicts],
    )


def run_suite(
    cases: Sequence[SuiteCase],
    out: str | Path,
    *,
    jobs: int | None = None,
    junit: str | Path | None = None,
    progress: bool = False,
    executor: concurrent.futures.Executor | None = None,
) -> list[CaseResult]:
    """Run ``cases``; write ``out/results.md`` and, with ``junit``, the JUnit XML report.

    Returns the results of the cases that ran, in the order of ``cases``. On Ctrl-C
    the cases not yet started are cancelled, the reports of those done are written,
    and :class:`KeyboardInterrupt` propagates.
    """
    folder = Path(out)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the suite folder {folder}: {exc.strerror}") from None
    bar = _progress(len(cases)) if progress else None
    done: dict[int, CaseResult] = {}
    try:
        if executor is not None:
            _run_on(executor, cases, folder, done, bar)
        elif jobs == 1 or len(cases) <= 1:
            for index, case in enumerate(cases):
                done[index] = run_case(case, folder)
                if bar is not None:
                    bar.update(1)
        else:
            _run_pool(cases, folder, jobs, done, bar)
    finally:
        if bar is not None:
            bar.close()
        results = [done[i] for i in sorted(done)]
        write_markdown(results, folder / "results.md")
        if junit is not None:
            write_junit(results, Path(junit))
    return results


def _run_on(
    executor: concurrent.futures.Executor,
    cases: Sequence[SuiteCase],
    folder: Path,
    done: dict[int, CaseResult],
    bar: Any,
) -> None:
    """The cases on a caller's executor (``--executor``; the caller closes it)."""
    futures = {executor.submit(run_case, case, folder): i for i, case in enumerate(cases)}
    try:
        for future in concurrent.futures.as_completed(futures):
            done[futures[future]] = future.result()
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        for future in futures:
            future.cancel()
        raise


def _run_pool(
    cases: Sequence[SuiteCase],
    folder: Path,
    jobs: int | None,
    done: dict[int, CaseResult],
    bar: Any,
) -> None:
    with local_pool(jobs) as pool:
        try:
            _run_on(pool, cases, folder, done, bar)
        except KeyboardInterrupt:
            with contextlib.suppress(Exception):
                pool.shutdown(wait=False, cancel_futures=True)
            raise


def _progress(total: int) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc="hil-bench test", unit="case", leave=False)


def write_markdown(results: Sequence[CaseResult], path: Path) -> Path:
    """A Markdown table of the results (one row a case) and a last line of totals."""
    lines = [
        "| case | result | ended by | final error px | wall s | message |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        final = r.summary.get("final_error_px")
        lines.append(
            f"| `{r.case.case_id}` | {'pass' if r.passed else 'FAIL'} | {r.reason} | "
            f"{'n/a' if final is None else f'{final:.3f}'} | {r.wall_s:.2f} | "
            f"{r.message.replace('|', '/')} |"
        )
    passed = sum(r.passed for r in results)
    lines.append("")
    lines.append(f"{passed} of {len(results)} cases passed")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def write_junit(results: Sequence[CaseResult], path: Path) -> Path:
    """The JUnit XML report: one testcase per run, failures with their message, the
    summary numbers as properties."""
    import junitparser

    jp: Any = junitparser  # partly untyped: used through Any
    suite = jp.TestSuite("hil-bench")
    for r in results:
        case = jp.TestCase(r.case.case_id, classname=r.case.name, time=_finite_or_zero(r.wall_s))
        properties = jp.Properties()
        properties.add_property(jp.Property("scenario_file", str(r.case.path)))
        properties.add_property(jp.Property("ended_by", r.reason))
        properties.add_property(jp.Property("exit_code", str(r.exit_code)))
        for name in _SUMMARY_PROPERTIES:
            value = r.summary.get(name)
            if value is not None:
                properties.add_property(jp.Property(name, str(value)))
        for number, line in enumerate(r.verdicts):
            properties.add_property(jp.Property(f"verdict_{number}", line))
        case.append(properties)
        if r.reason == "error":
            case.result = [jp.Error(r.message)]
        elif not r.passed:
            case.result = [jp.Failure(r.message)]
        suite.add_testcase(case)
    suite.update_statistics()
    xml = jp.JUnitXml("hil-bench")
    xml.add_testsuite(suite)
    path.parent.mkdir(parents=True, exist_ok=True)
    xml.write(str(path), pretty=True)
    return path


def _finite_or_zero(value: float) -> float:
    return value if math.isfinite(value) else 0.0
