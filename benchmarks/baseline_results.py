"""Regenerate docs/results.md's table and figures: every controller on every case.

Runs ``hil-bench compare`` with the committed tuning
(``hil_bench/controllers/tuned.toml``) for all eight controllers on all thirteen
built-in cases over seeds 1-3 (lockstep, deterministic), then rewrites the part of
docs/results.md between ``<!-- table:begin -->`` and ``<!-- table:end -->`` with the
comparison table, and copies the per-case plots of the cases the page shows into
docs/figures/.

    .venv/bin/python benchmarks/baseline_results.py [--out runs/results] [--jobs 2]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hil_bench.compare import CASES, compare, load_cases, load_controllers  # noqa: E402

CONTROLLERS = "adrc,adrc_tuned,ladrc,pid,broyden,broyden_dynamic,kalman,true_jacobian"
SHOWN = ("static", "circle", "experiment", "latency-80", "noise-3x")
BEGIN, END = "<!-- table:begin -->", "<!-- table:end -->"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "results")
    parser.add_argument("--jobs", type=int, default=None)
    parser.add_argument("--page", type=Path, default=ROOT / "docs" / "results.md")
    args = parser.parse_args()
    controllers = load_controllers(CONTROLLERS)
    cases = load_cases(",".join(CASES))
    if args.out.exists():
        shutil.rmtree(args.out)
    started = time.perf_counter()
    compare(controllers, cases, [1, 2, 3], args.out, jobs=args.jobs)
    wall_s = time.perf_counter() - started
    table = (args.out / "compare.md").read_text(encoding="utf-8")
    page = args.page.read_text(encoding="utf-8")
    head, _, rest = page.partition(BEGIN)
    _, _, tail = rest.partition(END)
    stamp = (
        f"\n_{len(controllers)} controllers x {len(cases)} cases x 3 seeds, "
        f"{time.strftime('%Y-%m-%d')}, {wall_s:.0f} s on this machine; medians over the seeds._\n\n"
    )
    args.page.write_text(f"{head}{BEGIN}{stamp}{table}{END}{tail}", encoding="utf-8")
    figures = ROOT / "docs" / "figures"
    for name in SHOWN:
        shutil.copy(args.out / f"case-{name}.png", figures / f"compare_{name}.png")
    print(f"table written into {args.page}; figures compare_*.png in {figures}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
