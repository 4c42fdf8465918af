"""``hil-bench compare`` (controllers x cases x seeds) and ``hil-bench tune``."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .options import add_executor_option

if TYPE_CHECKING:
    from .options import Subcommands

__all__ = ["add_compare", "add_tune"]


def _seeds(text: str) -> list[int]:
    from hil_bench.errors import ConfigError

    try:
        if "," not in text and "-" not in text:
            count = int(text)
            if count < 1:
                raise ValueError
            return list(range(1, count + 1))
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(
            f"--seeds {text!r}: a count (3: seeds 1..3) or a list of whole numbers (1,4,9)"
        ) from None
    return seeds


def _cmd_compare(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from hil_bench.compare import compare, load_cases, load_controllers, summary_table

    controllers = load_controllers(args.controllers, Path(args.params) if args.params else None)
    cases = load_cases(args.cases)
    seeds = _seeds(args.seeds)
    out = Path(args.out) if args.out else Path("runs") / "compare" / time.strftime("%Y%m%d-%H%M%S")
    from hil_bench.executors import open_executor

    try:
        with open_executor(args.executor, args.jobs) as executor:
            rows = compare(
                controllers, cases, seeds, out, executor=executor, progress=not args.no_progress
            )
    except KeyboardInterrupt:
        print(f"interrupted: the cells done are in {out / 'compare.csv'}")
        return 130
    for r in summary_table(rows, cases, controllers):
        print(
            f"{r['case']:12s} {r['controller']:16s} success {r['success'] * r['runs']:.0f}/"
            f"{r['runs']}  {r['failures']}"
        )
    print(f"table: {out / 'compare.md'}, {out / 'compare.csv'}; plots: {out}/case-*.png")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from hil_bench import __version__
    from hil_bench.tuning import SPACES, tune, write_controllers_file

    names = [n.strip() for n in args.controllers.split(",") if n.strip()] or list(SPACES)
    seeds = _seeds(args.seeds)
    entries: dict[str, dict[str, object]] = {"adrc": {"kind": "adrc"}}
    for name in names:
        started = time.perf_counter()
        entries[name] = tune(name, args.trials, seeds)
        print(f"{name}: cost {entries[name]['cost']:.1f} ({time.perf_counter() - started:.0f} s)")
    header = (
        f"Controllers tuned by: hil-bench tune --controllers {','.join(names)} --trials "
        f"{args.trials} --seeds {','.join(map(str, seeds))}\n"
        f"hil-bench {__version__}, {time.strftime('%Y-%m-%d')}; paper-static, cost = ITAE + "
        "0.01 effort (+10 000 if not settled; true_jacobian: speed alone), Optuna TPE "
        "seeded 0 (docs/baselines.md).\n"
        "[adrc] is the paper's ADRC with the scenario's own tables, untuned."
    )
    path = write_controllers_file(Path(args.out), entries, header)
    print(f"controllers file: {path}")
    return 0


def add_compare(sub: Subcommands) -> None:
    """``hil-bench compare --controllers A,B --cases C,D --seeds N --out DIR [--jobs N]``."""
    p = sub.add_parser(
        "compare", help="the ADRC against the baselines: controllers x cases x seeds"
    )
    p.add_argument(
        "--controllers",
        default="adrc,adrc_tuned,ladrc,pid,broyden,broyden_dynamic,kalman,true_jacobian",
        help="comma-separated names from the controllers file, or bare kinds",
    )
    p.add_argument("--cases", default="static", help="comma-separated case names, or a .toml file")
    p.add_argument("--seeds", default="3", help="a count (seeds 1..N) or a list (default 3)")
    p.add_argument("--params", help="a controllers file (default: the committed tuning)")
    p.add_argument("--out", help="output folder (default runs/compare/TIMESTAMP)")
    p.add_argument("--jobs", type=int, help="worker processes (default: the cores)")
    add_executor_option(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_compare)


def add_tune(sub: Subcommands) -> None:
    """``hil-bench tune --controllers A,B --trials N --out FILE``."""
    p = sub.add_parser("tune", help="tune controllers' gains on paper-static (Optuna)")
    p.add_argument("--controllers", default="", help="comma-separated (default: all)")
    p.add_argument("--trials", type=int, default=40, help="trials per controller (default 40)")
    p.add_argument("--seeds", default="1,2,3", help="seeds to average over (default 1,2,3)")
    p.add_argument("--out", required=True, help="the controllers file to write")
    p.set_defaults(func=_cmd_tune)
