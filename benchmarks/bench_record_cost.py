"""What ``--record`` costs a lockstep analytic run: the same run with and without it.

``paper-static`` (12 s simulated, 665 ticks with the probe; ``--duration-s`` for
another length) on the in-process sim
driver, lockstep, analytic, no figures, run in this process in interleaved pairs
(unrecorded, recorded), after one recorded warm-up run (rerun's import and first
stream are not counted). Two figures per run:

* the loop: ``RunResult.wall_s``, the loop's wall time (the critical path a
  recording must stay off: per tick it only appends the row to a list);
* the whole run: ``run_scenario`` from the call to its return, and for the recorded
  run also the recorder's setup and its close (the worker's last batch, the flush to
  the ``.rrd`` file): its wall time, and the CPU time of the whole process over it
  (every thread: the loop, the recorder's, rerun's own), which other processes on a
  shared machine do not move.

Medians over the pairs, and the slowdown of each (recorded / unrecorded - 1). Target
(issue 19): the loop's slowdown within 25 %; exits 1 when it is not. The load average
is printed before and after: the machine is shared, and a busy one moves both arms.

    .venv/bin/python benchmarks/bench_record_cost.py [--pairs N] [--duration-s S]

``--realtime`` instead runs ``paper-static`` in real time at 50 Hz on the sim driver
(analytic, ``--duration-s`` each, default 15 s), in interleaved pairs (which arm goes
first alternates), and compares the loop's p99 |period error| with and without the
recording: each run's, their medians per arm, and the p99 of each arm's ticks pooled
over its runs. A run's p99 rests on its few worst ticks (6 of 600 at 12 s), so single
runs here scatter by 10 x either way; the pooled p99 rests on ``pairs`` times as many.
Target (issue 19): with ``--record`` within 1.2 x of without, by the pooled p99;
exits 1 when not. It also prints, within the recorded runs, the p99 of the two ticks
after each batch's hand-over (when the sender pickles the batch and the child converts
it) against the other ticks of the same runs: a comparison the machine's drift between
runs does not move. ``--idle-child`` adds a third arm: a recorder whose child is
started and whose file holds the static scene, but which is handed no tick (what the
child's mere presence costs); the arms then take turns going first.

    .venv/bin/python benchmarks/bench_record_cost.py --realtime [--pairs N] [--duration-s S]
        [--idle-child]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from _load import load_average

from hil_bench.runner import run_scenario
from hil_bench.runner.recording import RecordingScene, TickRecorder, require_rerun
from hil_bench.scenarios import load_scenario

TARGET_SLOWDOWN = 0.25

LATE_US = 200.0
"""A real-time tick whose |period error| exceeds this, us, is counted as a stall."""


class _TimedRecorder(TickRecorder):
    """A recorder that times its ``open`` (the stream, the blueprint, the static scene)
    and its ``loop_ended`` (the last ticks recorded, the flush started), s."""

    open_s = 0.0
    ended_s = 0.0

    def open(self, run_dir: Path, *, lockstep: bool = False) -> dict[str, Any]:
        started = time.perf_counter()
        info = super().open(run_dir, lockstep=lockstep)
        self.open_s = time.perf_counter() - started
        return info

    def loop_ended(self) -> None:
        started = time.perf_counter()
        super().loop_ended()
        self.ended_s = time.perf_counter() - started


class _HandOverRecorder(TickRecorder):
    """A recorder that notes the run-log row each batch hand-over came before."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.hand_over_rows: list[int] = []

    def _hand_over(self, now_s: float) -> None:
        if self._batch.rows:
            self.hand_over_rows.append(self._batch.first_row + len(self._batch.rows))
        super()._hand_over(now_s)


LOCKSTEP_DURATION_S = 12.0
"""The lockstep runs' simulated length, s, unless ``--duration-s`` says otherwise."""


def _run(
    out: Path, record: bool, duration_s: float = LOCKSTEP_DURATION_S
) -> tuple[float, float, float, int, float, float, float]:
    """(loop wall s, whole run wall s, whole run CPU s, ticks, recorder open s, its loop
    end s, its close s) of one ``duration_s`` s lockstep run in ``out``."""
    overrides = ["run.mode=analytic", 'run.time_mode="lockstep"', f"run.duration_s={duration_s}"]
    scenario, path = load_scenario("paper-static", overrides)
    started, cpu_started = time.perf_counter(), time.process_time()
    recorder = None
    if record:
        recorder = _TimedRecorder(RecordingScene.of(scenario), record_path=out / "run.rrd")
    result = run_scenario(scenario, out, base_dir=path.parent, figures=False, recorder=recorder)
    close_started = time.perf_counter()
    if recorder is not None:
        recorder.close()
        if recorder.failure is not None:
            raise SystemExit(f"the recording failed: {recorder.failure}")
    ended = time.perf_counter()
    whole_s, cpu_s = ended - started, time.process_time() - cpu_started
    ticks = result.loop.ticks if result.loop is not None else 0
    open_s = recorder.open_s if recorder is not None else 0.0
    ended_s = recorder.ended_s if recorder is not None else 0.0
    return result.wall_s, whole_s, cpu_s, ticks, open_s, ended_s, ended - close_started


class _IdleRecorder(TickRecorder):
    """A recorder opened (its child started, the file and the static scene written) but
    handed no tick: what the child's presence alone costs a real-time loop."""

    def tick(self, outcome: Any, row: Any) -> None:
        """Keep nothing."""


WITHOUT, WITH, IDLE = "without", "with --record", "child idle"
"""The real-time arms: no recorder; recording; a recorder's child open but fed nothing."""


def _realtime_errors_us(
    out: Path, arm: str, duration_s: float
) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """|period error| of every tick of one real-time run in ``out``, us (NaN: none), and
    which ticks were the two after a batch's hand-over (none where not recorded)."""

    from hil_bench.telemetry import read_run_log

    overrides = ["run.mode=analytic", 'run.time_mode="realtime"', f"run.duration_s={duration_s}"]
    scenario, path = load_scenario("paper-static", overrides)
    recorder: TickRecorder | None = None
    if arm == WITH:
        recorder = _HandOverRecorder(RecordingScene.of(scenario), record_path=out / "run.rrd")
    elif arm == IDLE:
        recorder = _IdleRecorder(RecordingScene.of(scenario), record_path=out / "run.rrd")
    result = run_scenario(scenario, out, base_dir=path.parent, figures=False, recorder=recorder)
    if recorder is not None:
        recorder.close()
        if recorder.failure is not None:
            raise SystemExit(f"the recording failed: {recorder.failure}")
    errors = np.abs(np.asarray(read_run_log(result.log_path)["period_error_s"], dtype=float))
    if not np.isfinite(errors).any():
        raise SystemExit(f"the run in {out} logged no period error")
    after = np.zeros(errors.shape, dtype=bool)
    if isinstance(recorder, _HandOverRecorder):
        for row in recorder.hand_over_rows:
            after[row : row + 2] = True
    return errors * 1e6, after


def realtime(pairs: int, duration_s: float, idle: bool) -> None:
    """The real-time comparison (see the module docstring); ``idle``: a third arm."""
    print(f"load average before: {load_average()}")
    names = [WITHOUT, WITH, *([IDLE] if idle else [])]
    arms: dict[str, list[npt.NDArray[Any]]] = {name: [] for name in names}
    near: list[npt.NDArray[Any]] = []  # recorded ticks right after a hand-over
    rest: list[npt.NDArray[Any]] = []  # the other recorded ticks
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(pairs):
            shift = k % len(names)  # which arm goes first turns round
            for arm in names[shift:] + names[:shift]:
                out = Path(tmp) / f"{k}-{names.index(arm)}"
                errors, after = _realtime_errors_us(out, arm, duration_s)
                finite = np.isfinite(errors)
                arms[arm].append(errors[finite])
                if arm == WITH:
                    near.append(errors[finite & after])
                    rest.append(errors[finite & ~after])
    print(f"load average after:  {load_average()}")
    runs = {arm: [float(np.percentile(e, 99)) for e in errors] for arm, errors in arms.items()}
    pooled = {arm: float(np.percentile(np.concatenate(e), 99)) for arm, e in arms.items()}
    ratio = pooled[WITH] / pooled[WITHOUT]
    print(
        f"paper-static, sim, real time at 50 Hz, analytic, {duration_s:g} s a run, {pairs} "
        f"interleaved rounds; p99 |period error| of each run, its median, and the ticks "
        f"pooled per arm:"
    )
    for arm in names:
        print(
            f"  {arm:13} {', '.join(f'{v:.0f}' for v in runs[arm])} us; median "
            f"{statistics.median(runs[arm]):.0f} us; pooled {pooled[arm]:.0f} us"
        )
    print(f"  with / without (pooled) {ratio:.2f}")
    late = {arm: np.concatenate(e) for arm, e in arms.items()}
    print(
        "ticks off by more than "
        f"{LATE_US:.0f} us (the VM's stalls, which set a p99 where they are near 1 % of "
        "the ticks): "
        + ", ".join(
            f"{arm} {int((t > LATE_US).sum())} of {t.size} "
            f"({100 * float((t > LATE_US).mean()):.2f} %)"
            for arm, t in late.items()
        )
    )
    ticks_near, ticks_rest = np.concatenate(near), np.concatenate(rest)
    print(
        f"within the recorded runs, the machine's drift aside: the two ticks after each "
        f"hand-over p99 {np.percentile(ticks_near, 99):.0f} us ({ticks_near.size} ticks), "
        f"the others {np.percentile(ticks_rest, 99):.0f} us ({ticks_rest.size})"
    )
    ok = ratio <= 1.2
    print(f"{'within' if ok else 'OVER'} the target of 1.2 x (pooled p99)")
    sys.exit(0 if ok else 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=5, help="interleaved pairs of runs")
    parser.add_argument("--realtime", action="store_true", help="the real-time comparison")
    parser.add_argument(
        "--idle-child",
        action="store_true",
        help="--realtime: a third arm, a recorder's child open but handed no tick",
    )
    parser.add_argument(
        "--duration-s", type=float, help="simulated s per run (default 12; --realtime: 15)"
    )
    args = parser.parse_args()
    require_rerun("bench_record_cost")
    if args.realtime:
        realtime(args.pairs, 15.0 if args.duration_s is None else args.duration_s, args.idle_child)
    duration_s = LOCKSTEP_DURATION_S if args.duration_s is None else args.duration_s
    print(f"load average before: {load_average()}")
    tables: dict[str, dict[bool, list[float]]] = {
        name: {False: [], True: []} for name in ("loop", "whole run", "whole CPU")
    }
    opens, ends, closes = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        ticks = _run(Path(tmp) / "warm-up", True, duration_s)[3]
        for k in range(args.pairs):
            for record in (False, True):
                measured = _run(Path(tmp) / f"{k}-{record}", record, duration_s)
                for table, value in zip(tables.values(), measured[:3], strict=True):
                    table[record].append(value)
                if record:
                    opens.append(measured[4])
                    ends.append(measured[5])
                    closes.append(measured[6])
        rrd_bytes = (Path(tmp) / "0-True" / "run.rrd").stat().st_size
    print(f"load average after:  {load_average()}")
    print(
        f"paper-static, sim, lockstep, analytic, {ticks} ticks ({duration_s:g} s simulated), "
        f"{args.pairs} interleaved pairs, medians; recording {rrd_bytes / 1e6:.2f} MB"
    )
    slowdowns = {}
    for name, table in tables.items():
        bare, recorded = statistics.median(table[False]), statistics.median(table[True])
        slowdowns[name] = recorded / bare - 1.0
        print(
            f"  {name:9s}: without {bare * 1e3:7.1f} ms ({bare / ticks * 1e6:5.1f} us/tick), "
            f"with --record {recorded * 1e3:7.1f} ms ({recorded / ticks * 1e6:5.1f} us/tick): "
            f"{slowdowns[name] * 100:+.1f} %"
        )
    print(
        f"  of the whole run's difference: the recorder's open (stream, blueprint, scene) "
        f"{statistics.median(opens) * 1e3:.1f} ms, the loop's end (the last batch "
        f"recorded, the flush started) {statistics.median(ends) * 1e3:.1f} ms, its close (the "
        f"events, the rest of the flush) {statistics.median(closes) * 1e3:.1f} ms"
    )
    ok = slowdowns["loop"] <= TARGET_SLOWDOWN
    print(
        f"the loop's slowdown {slowdowns['loop'] * 100:+.1f} % "
        f"{'within' if ok else 'OVER'} the target of {TARGET_SLOWDOWN * 100:.0f} %"
    )
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
