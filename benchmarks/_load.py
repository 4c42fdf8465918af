"""The load average as the benchmarks report it beside their figures."""

from __future__ import annotations

import os

__all__ = ["load_average"]


def load_average() -> str:
    """The 1, 5 and 15 min load averages and the CPU count, in one phrase."""
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} {five:.2f} {fifteen:.2f} (1, 5, 15 min; {os.cpu_count()} CPUs)"
