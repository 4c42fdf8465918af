"""Real time against the V+ dialect: the same controller, the normal server against
``--robot-dialect vplus``, in interleaved pairs, compared as distributions.

Issue 18 asks that ``paper-static`` in real time give the same result against the
plant server in its V+ dialect as against the normal one: within 0.5 px, and within
one sample in settling. A real-time run is not deterministic (its wake-ups, the
servo cycle's phase, the dialect's held pushes), so one run against each server says
little: this script runs ``--pairs`` pairs, each a fresh ``hil-bench plant``
subprocess (``--watchdog-ms 100``) and ``run_scenario`` in this process at 50 Hz,
alternating which server goes first, and prints for every run the final error, the
tail RMS error (the last ``run.tail_s``, 2 s: 100 samples, so the image noise
averages out), the settling sample, stale observations and lost commands; then the
medians per server, and the normal server's own spread (its max - min), which is
the scale any difference is read against. It exits 1 unless the medians of the
tail RMS error are within 0.5 px and the median settling samples within one sample,
and when any run failed (its end and why are printed) or never settled.

    .venv/bin/python benchmarks/bench_vplus_realtime.py [--pairs 9] [--duration-s 12] [--hold-ms MS]

Not a test: real time on a shared machine. The lockstep comparison is a test
(``tests/drivers/socket/test_vplus_runs.py``).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
from pathlib import Path

from _load import load_average
from _servers import socket_plant

from hil_bench.runner import run_scenario
from hil_bench.scenarios import load_scenario

ARMS = ("normal", "vplus")
TARGET_PX = 0.5
TARGET_SAMPLES = 1


def _run(arm: str, duration_s: float, out: Path, hold_ms: float | None) -> dict[str, float]:
    """One real-time run against a fresh plant server of ``arm``."""
    dialect: tuple[str, ...] = ()
    if arm == "vplus":
        dialect = ("--robot-dialect", "vplus")
        if hold_ms is not None:
            dialect += ("--vplus-hold-ms", f"{hold_ms:g}")
    with socket_plant("--watchdog-ms", "100", "--scenario", "paper-static", *dialect) as uri:
        overrides = [
            'run.time_mode="realtime"',
            "run.mode=analytic",
            f"run.duration_s={duration_s}",
            f'run.driver="{uri}"',
        ]
        scenario, path = load_scenario("paper-static", overrides)
        result = run_scenario(scenario, out, base_dir=path.parent, figures=False)
    summary = result.summary
    settle = summary.samples_to_settle
    if result.exit_code != 0:  # (a run that did not do its job says why, and the script fails)
        why = result.stop.message if result.stop is not None else result.reason
        print(f"     {arm} run ended {result.reason} (exit {result.exit_code}): {why}")
    return {
        "exit": float(result.exit_code),
        "final_px": float("nan") if summary.final_error_px is None else summary.final_error_px,
        "tail_rms_px": float("nan")
        if summary.rms_error_tail_px is None
        else summary.rms_error_tail_px,
        "settle": float("nan") if settle is None else float(settle),
        "stale": float(result.counts.get("stale_observations", 0)),
        "lost": float(result.counts.get("lost_commands", 0)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--pairs", type=int, default=9)
    parser.add_argument("--duration-s", type=float, default=12.0)
    parser.add_argument(
        "--hold-ms", type=float, help="the dialect's --vplus-hold-ms (default: the dialect's)"
    )
    args = parser.parse_args()
    load_before = load_average()
    runs: dict[str, list[dict[str, float]]] = {arm: [] for arm in ARMS}
    print(f"paper-static, real time at 50 Hz, analytic, {args.duration_s:g} s a run, "
          f"{args.pairs} pairs")  # fmt: skip
    print("pair arm      final px  tail RMS px  settled at  stale  lost")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.pairs):
            order = ARMS if k % 2 == 0 else ARMS[::-1]
            for arm in order:
                m = _run(arm, args.duration_s, Path(tmp) / f"{k}-{arm}", args.hold_ms)
                runs[arm].append(m)
                print(f"{k:4d} {arm:7s} {m['final_px']:9.2f}  {m['tail_rms_px']:11.3f}  "
                      f"{m['settle']:10.0f}  {m['stale']:5.0f}  {m['lost']:4.0f}")  # fmt: skip
    failed = {arm: sum(r["exit"] != 0 for r in runs[arm]) for arm in ARMS}
    unsettled = {arm: sum(math.isnan(r["settle"]) for r in runs[arm]) for arm in ARMS}
    if any(failed.values()) or any(unsettled.values()):  # (no median over those: fail)
        print(f"runs that failed: {failed}; runs that never settled: {unsettled}")
        sys.exit(1)
    medians = {
        arm: {key: statistics.median(r[key] for r in runs[arm]) for key in runs[arm][0]}
        for arm in ARMS
    }
    spread = {
        key: max(r[key] for r in runs["normal"]) - min(r[key] for r in runs["normal"])
        for key in ("final_px", "tail_rms_px", "settle")
    }
    for arm in ARMS:
        m = medians[arm]
        print(f"median {arm:7s} final {m['final_px']:.2f} px, tail RMS {m['tail_rms_px']:.3f} px,"
              f" settled at {m['settle']:.0f}")  # fmt: skip
    print(f"the normal server's own spread (max - min): final {spread['final_px']:.2f} px, "
          f"tail RMS {spread['tail_rms_px']:.3f} px, "
          f"settling {spread['settle']:.0f} samples")  # fmt: skip
    d_tail = abs(medians["vplus"]["tail_rms_px"] - medians["normal"]["tail_rms_px"])
    d_final = abs(medians["vplus"]["final_px"] - medians["normal"]["final_px"])
    d_settle = abs(medians["vplus"]["settle"] - medians["normal"]["settle"])
    ok = d_tail <= TARGET_PX and d_settle <= TARGET_SAMPLES
    print(f"vplus - normal, medians: tail RMS {d_tail:.3f} px, final {d_final:.2f} px, "
          f"settling {d_settle:.0f} samples: {'within' if ok else 'NOT within'} "
          f"{TARGET_PX} px and {TARGET_SAMPLES} sample (tail RMS, settling)")  # fmt: skip
    print(f"load average before: {load_before}; after: {load_average()}")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
