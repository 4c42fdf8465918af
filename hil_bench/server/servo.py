"""The real-time servo loop of a plant server: one cycle every ``servo_period_s``.

Each cycle, under the core's lock, a real-time session (if one is open) reports
its state (handed to ``publish``: the transport sends it, a socket line, CAN
frames) and is then advanced by exactly one servo period. Reporting first keeps
plant time on the wall clock: the report stamped ``t_k`` leaves at the cycle that
starts at ``t_k``, and a command that arrived before that cycle moves the hand from
``t_k`` on, so the end-to-end latency (capture to motion) is never shorter than the
wait for the next cycle, as on a real controller. Deadlines are
absolute (``t0 + k * servo_period_s``); a cycle that ends past the next deadline
is counted as an overrun and the loop skips to the next future deadline — plant
time then lags the wall clock by the skipped cycles, exactly as a real
controller that missed trajectory cycles would.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from hil_bench.clock import Clock, MonotonicClock, next_slot
from hil_bench.errors import HilBenchError, LinkError
from hil_bench.server.core import PlantServerCore
from hil_bench.server.sample import PlantSample

Publish = Callable[[PlantSample], None]


class ServoLoop:
    """Runs servo cycles in a background thread until :meth:`stop`.

    Args:
        core: the robot whose real-time session is advanced.
        publish: called with each cycle's state report (from the servo thread).
        clock: the real-time clock; by default sleep, then spin the last 1 ms (the
            plant's servo keeps its fixed margin: the learned one is the controller
            loop's, docs/loop.md).
    """

    def __init__(self, core: PlantServerCore, publish: Publish, clock: Clock | None = None) -> None:
        self.core = core
        self.publish = publish
        self.clock: Clock = clock if clock is not None else MonotonicClock(spin_s=1e-3)
        self.cycles = 0
        self.overruns = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        #: the exception that ended the loop, if one did
        self.error: BaseException | None = None

    def start(self) -> None:
        """Start the servo thread."""
        self._thread = threading.Thread(target=self._run, name="servo", daemon=True)
        self._thread.start()

    def raise_if_failed(self) -> None:
        """Raise what ended the servo thread, if anything did: a :class:`HilBenchError`
        as it is, anything else as a :class:`LinkError` naming it (one line)."""
        error = self.error
        if error is None:
            return
        if isinstance(error, HilBenchError):
            raise error
        raise LinkError(f"the servo loop failed: {type(error).__name__}: {error}")

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop the servo thread and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    def cycle(self) -> PlantSample | None:
        """One servo cycle now (the thread calls this; tests may call it directly)."""
        with self.core.lock:
            session = self.core.realtime_session
            if session is None:
                return None
            # report the state at the cycle's start, then compute the cycle: the report
            # stamped t_k leaves at wall time t_k (not the state of t_k + T, computed
            # ahead), and a command that arrived before it moves the hand from t_k on
            state = session.sample()
            session.advance(self.core.servo_period_s)
        self.publish(state)
        return state

    def _run(self) -> None:
        period_s = self.core.servo_period_s
        clock = self.clock
        t0 = clock.now_s()
        k = 0
        try:
            while not self._stop.is_set():
                clock.wait_until_s(t0 + k * period_s)
                self.cycle()
                self.cycles += 1
                following = next_slot(k, clock.now_s() - t0, period_s)
                if following > k + 1:
                    self.overruns += 1
                k = following
        except Exception as exc:  # kept for the owner to report (not a thread traceback)
            self.error = exc
