"""What the shipped scenarios measure over seeds: the ranges their ``[expect]`` tables
are set against (docs/reproduction.md).

Runs each shipped scenario (lockstep, the in-process ``sim`` driver) for seeds 1..N
and prints, per scenario, each expectation's limit and the measured minimum and
maximum, plus whether every seed passed. Deterministic: no timing is measured.

    .venv/bin/python benchmarks/expectations_over_seeds.py [--seeds 8] [--scenario NAME ...]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hil_bench.runner import run_scenario  # noqa: E402
from hil_bench.scenarios import load_scenario  # noqa: E402

SHIPPED = ("paper-static", "paper-circle", "paper-experiment")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8, help="seeds 1..N (default 8)")
    parser.add_argument("--scenario", action="append", help="a shipped scenario (repeatable)")
    args = parser.parse_args()
    failed = 0
    for name in args.scenario or SHIPPED:
        measured: dict[str, list[float]] = {}
        limits: dict[str, float] = {}
        passes = 0
        with tempfile.TemporaryDirectory() as tmp:
            for seed in range(1, args.seeds + 1):
                scenario, path = load_scenario(name, [f"run.seed={seed}"])
                result = run_scenario(
                    scenario, Path(tmp) / str(seed), base_dir=path.parent, figures=False
                )
                passes += result.exit_code == 0
                for verdict in result.verdicts:
                    limits[verdict.name] = verdict.limit
                    if verdict.measured is not None:
                        measured.setdefault(verdict.name, []).append(verdict.measured)
        print(f"## {name}: {passes} of {args.seeds} seeds pass")
        print("| expectation | limit | measured min | measured max |")
        print("|---|---|---|---|")
        for key, limit in limits.items():
            values = measured.get(key, [])
            low = f"{min(values):.4g}" if values else "n/a"
            high = f"{max(values):.4g}" if values else "n/a"
            print(f"| {key} | {limit:g} | {low} | {high} |")
        print()
        failed += passes != args.seeds
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
