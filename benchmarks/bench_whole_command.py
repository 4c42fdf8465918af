"""The whole command: ``hil-bench run paper-static`` (12 s simulated, sim, analytic,
lockstep), figures included, against its floors, interleaved in one run.

Arms, each a fresh process writing a fresh run folder, in turn over ``--rounds``:

* ``ours``: ``hil-bench run paper-static`` as the README's first command runs it (the
  summary, verdicts, ``meta.json`` and the five figures);
* ``no figures``: the same with ``--no-figures`` (the floor of the run itself);
* ``python``: ``python -c pass``, the interpreter's own start-up (the floor of any
  command).

Prints each arm's median and range of wall seconds (and CPU seconds, user + system),
the figures' share (``ours`` minus ``no figures``, per round), the load average before
and after, and whether ``ours`` met issue 16's target (<= 0.8 s) at its median and in
how many rounds. Exit 0 if the median met it. ``--load N`` runs N busy-looping
processes beside every arm (the machine loaded: on 2 cores, ``--load 1`` leaves one).

    .venv/bin/python benchmarks/bench_whole_command.py [--rounds 8] [--load N]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 0.8
HIL_BENCH = Path(sys.executable).with_name("hil-bench")


def _timed(command: list[str]) -> tuple[float, float]:
    """(wall s, CPU s of the child) of one command, which must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)}: exit {done.returncode}: {done.stderr[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _line(name: str, values: list[float]) -> str:
    return f"{statistics.median(values):.3f} s ({min(values):.3f}-{max(values):.3f})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--load", type=int, default=0, help="busy-looping processes beside")
    args = parser.parse_args()
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.load)]
    try:
        return _measure(args.rounds, args.load)
    finally:
        for process in busy:
            process.kill()
            process.wait()


def _measure(rounds: int, load: int) -> int:
    load_before = os.getloadavg()
    arms: dict[str, list[tuple[float, float]]] = {"ours": [], "no figures": [], "python": []}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(rounds):
            out = Path(tmp) / f"round-{k}"
            run = [str(HIL_BENCH), "run", "paper-static", "--no-progress"]
            arms["ours"].append(_timed([*run, "--out", str(out / "ours")]))
            arms["no figures"].append(
                _timed([*run, "--no-figures", "--out", str(out / "no-figures")])
            )
            arms["python"].append(_timed([sys.executable, "-c", "pass"]))
            figures = sorted(p.name for p in (out / "ours").glob("*.png"))
            if len(figures) != 5:
                raise SystemExit(f"ours wrote {figures}, not the five figures")
    load_after = os.getloadavg()
    beside = f", beside {load} busy-looping processes" if load else ""
    print(f"hil-bench run paper-static, {rounds} interleaved rounds{beside}, wall (CPU) seconds:")
    for name, values in arms.items():
        walls, cpus = [v[0] for v in values], [v[1] for v in values]
        print(f"  {name:11s} {_line(name, walls)}   CPU {_line(name, cpus)}")
    share = [o[0] - n[0] for o, n in zip(arms["ours"], arms["no figures"], strict=True)]
    print(f"  figures (ours - no figures, per round) {_line('share', share)}")
    walls = [v[0] for v in arms["ours"]]
    within = sum(w <= TARGET_S for w in walls)
    median = statistics.median(walls)
    print(
        f"target <= {TARGET_S} s: median {median:.3f} s "
        f"{'met' if median <= TARGET_S else 'NOT met'}, {within} of {len(walls)} rounds within"
    )
    print("load average before " + " ".join(f"{v:.2f}" for v in load_before)
          + ", after " + " ".join(f"{v:.2f}" for v in load_after))  # fmt: skip
    return 0 if median <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
