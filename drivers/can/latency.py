"""Command-to-application latency, measured on the controller's clock.

A command's latency is the arrival time of the first state frame reporting it
applied minus the time the command was sent, both ``time.perf_counter`` seconds
on the controller. A command superseded before the plant applied it (two
commands within one servo cycle) has none.
"""

from __future__ import annotations

__all__ = ["LatencyMeter"]


class LatencyMeter:
    """Remembers send times and turns "applied" reports into latencies.

    Args:
        keep: how many unresolved send times to remember at most.
    """

    def __init__(self, keep: int = 256) -> None:
        self.keep = keep
        self._sent_s: dict[int, float] = {}
        self._resolved_seq = -1
        self._new_s: float | None = None
        #: every latency measured, s, in order
        self.samples_s: list[float] = []

    def sent(self, seq: int, at_s: float) -> None:
        """Command ``seq`` was sent at ``at_s`` (perf_counter s)."""
        self._sent_s[seq] = at_s
        if len(self._sent_s) > self.keep:
            for old in sorted(self._sent_s)[: self.keep // 2]:
                del self._sent_s[old]

    def applied(self, seq: int, arrival_s: float) -> float | None:
        """The plant reports ``seq`` applied, in a frame that arrived at ``arrival_s``.

        Returns the latency, s, the first time ``seq`` is reported; None after.
        """
        if seq <= self._resolved_seq or seq not in self._sent_s:
            return None
        latency_s = arrival_s - self._sent_s.pop(seq)
        for old in [s for s in self._sent_s if s < seq]:
            del self._sent_s[old]  # superseded, never applied on its own
        self._resolved_seq = seq
        self._new_s = latency_s
        self.samples_s.append(latency_s)
        return latency_s

    def take(self) -> float | None:
        """The newest latency measured since the last ``take``, or None."""
        latency_s, self._new_s = self._new_s, None
        return latency_s
