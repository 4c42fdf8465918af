"""Memory of a whole run against its length: max RSS of ``hil-bench run paper-static``.

Each run is a fresh process (lockstep, analytic) of ``--durations`` seconds simulated,
with its figures and without (``--no-figures``), and reports its own max RSS. The floor
is the shortest run's: issue 16's target is that a 1200 s run stays within 15 % of a
60 s run's.

    .venv/bin/python benchmarks/bench_run_memory.py [--durations 60,300,1200]

Deterministic in what it runs, not in what it measures (RSS varies by a few MB).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import json, resource, sys, time
from hil_bench.cli import main
started = time.perf_counter()
code = main(["run", "paper-static", "--set", f"run.duration_s={sys.argv[1]}", "--out", sys.argv[2],
             "--no-progress", *sys.argv[3:]])
print(json.dumps({"max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "wall_s": time.perf_counter() - started, "exit": code}))
"""


def measure(duration_s: float, figures: bool, out: Path) -> dict[str, float]:
    """One run in a fresh process: its max RSS (MB), wall time (s) and exit status."""
    extra = [] if figures else ["--no-figures"]
    done = subprocess.run([sys.executable, "-c", _CHILD, str(duration_s), str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, check=True)  # fmt: skip
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


TARGET_RATIO = 1.15
"""Issue 16: the longest run's max RSS within 15 % of the shortest's."""


def main() -> int:
    """Run the benchmark; 0 if the longest run is within the target, with and without
    figures, else 1."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", default="60,300,1200", help="simulated seconds")
    args = parser.parse_args()
    durations = [float(d) for d in args.durations.split(",")]
    load_before = os.getloadavg()[0]
    print(f"{'run':28s} {'max RSS MB':>10s} {'vs first':>9s} {'wall s':>7s}")
    verdicts = []
    with tempfile.TemporaryDirectory() as tmp:
        for figures in (True, False):
            first = ratio = None
            for k, duration_s in enumerate(durations):
                r = measure(duration_s, figures, Path(tmp) / f"{int(figures)}-{k}")
                first = first or r["max_rss_mb"]
                ratio = r["max_rss_mb"] / first
                name = f"{duration_s:g} s {'with' if figures else 'without'} figures"
                print(f"{name:28s} {r['max_rss_mb']:10.1f} {ratio:8.3f}x "
                      f"{r['wall_s']:7.1f}")  # fmt: skip
            assert ratio is not None
            verdicts.append((figures, ratio))
    met = all(ratio <= TARGET_RATIO for _, ratio in verdicts)
    shown = ", ".join(f"{'with' if f else 'without'} figures {r:.3f} x" for f, r in verdicts)
    print(f"target: the longest within {TARGET_RATIO} x the first: {shown}: "
          f"{'met' if met else 'NOT met'}; load average before {load_before:.2f}, "
          f"after {os.getloadavg()[0]:.2f}")  # fmt: skip
    return 0 if met else 1


if __name__ == "__main__":
    sys.exit(main())
