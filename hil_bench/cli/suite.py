"""``hil-bench test``: a suite of scenarios as test cases, with JUnit XML and Markdown."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .options import add_executor_option

if TYPE_CHECKING:
    from .options import Subcommands

__all__ = ["add_test"]


def _list(text: str | None) -> list[str]:
    return [] if not text else [item.strip() for item in text.split(",") if item.strip()]


def _cmd_test(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from hil_bench.errors import ConfigError
    from hil_bench.suite import collect_cases, run_suite

    try:
        seeds = [int(s) for s in _list(args.seeds)]
    except ValueError:
        raise ConfigError(f"--seeds {args.seeds!r}: must be whole numbers, e.g. 1,2,3") from None
    cases = collect_cases(args.paths, seeds=seeds, drivers=_list(args.drivers))
    out = Path(args.out) if args.out else Path("runs") / "tests" / time.strftime("%Y%m%d-%H%M%S")
    from hil_bench.executors import open_executor

    try:
        if args.executor:
            with open_executor(args.executor, args.jobs) as executor:
                results = run_suite(
                    cases, out, executor=executor, junit=args.junit, progress=not args.no_progress
                )
        else:
            results = run_suite(
                cases, out, jobs=args.jobs, junit=args.junit, progress=not args.no_progress
            )
    except KeyboardInterrupt:
        print(f"interrupted: the cases done are in {out / 'results.md'}")
        return 130
    for r in results:
        verdict = "pass" if r.passed else "FAIL"
        print(
            f"{verdict:4s}  {r.case.case_id}  ({r.reason}){'  ' + r.message if r.message else ''}"
        )
    passed = sum(r.passed for r in results)
    print(
        f"{passed} of {len(results)} cases passed; table: {out / 'results.md'}"
        + (f"; JUnit: {args.junit}" if args.junit else "")
    )
    return 0 if passed == len(results) else 1


def add_test(sub: Subcommands) -> None:
    """``hil-bench test [PATH ...] [--jobs N] [--junit FILE] [--out DIR]``."""
    test = sub.add_parser(
        "test", help="run a suite of scenarios as test cases (JUnit XML, Markdown table)"
    )
    test.add_argument(
        "paths",
        nargs="*",
        metavar="PATH",
        help="scenario files, folders of them, or shipped names (default: the shipped suite)",
    )
    test.add_argument("--jobs", type=int, help="worker processes (default: the cores; 1: here)")
    test.add_argument("--junit", help="write a JUnit XML report to this file")
    test.add_argument(
        "--out", help="folder for the runs and results.md (default runs/tests/TIMESTAMP)"
    )
    test.add_argument("--seeds", help="run every scenario with each seed, e.g. 1,2,3")
    test.add_argument("--drivers", help="run every scenario over each driver, e.g. sim,loopback")
    add_executor_option(test)
    test.add_argument("--no-progress", action="store_true", help="no progress bar")
    test.set_defaults(func=_cmd_test)
