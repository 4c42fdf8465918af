"""The V+ dialect of the plant server: lines as a V+ robot controller would send them.

``hil-bench plant --robot-dialect vplus`` checks a controller against a robot side's
number formats before a real cell (docs/real-cell.md). What changes, and only in what
the server sends and how it reads:

* **Numbers as V+ holds them.** A V+ REAL is single precision: every float is rounded
  to float32 (``numpy.float32``) and written as the shortest plain decimal that reads
  back to that float32 (no exponent: ``0.016``, ``379.99896``), with at most
  :data:`MAX_DECIMALS` decimals, as a V+ program writes a fixed number of them (so a
  magnitude below 5e-13, numerical noise here, is written ``0`` or ``-0``); every
  integer (``re``, ``applied``, ``status``) goes through a float32 too (exact below 2**24).
* **24-bit seqs.** The server numbers its own messages from ``seq_start`` and wraps
  16,777,215 -> 0; ``applied`` echoes the controller's command seq as a REAL holds it.
* **CR LF** ends every line (V+ ``WRITE`` ends a record so).
* **Fragments and coalescing.** Each line goes to TCP in 2 or 3 pieces cut at seeded
  random points, a pause of :data:`FRAGMENT_PAUSE_S` between them, so the controller
  reads half lines; now and then a pushed STATE is held back, as a TCP stack holds a
  small write back (Nagle), and sent with the next line if one comes within
  ``hold_s`` (the controller then reads several lines in one segment), else alone by
  a timer about ``hold_s`` later (never two held at once; the timer's thread must
  still be scheduled, so a busy machine delays it further). The default
  :data:`HOLD_S`, 2 ms, is a segment waiting for the one before it to be
  acknowledged on a cell's LAN: at a 16 ms servo cycle the next line seldom comes so
  soon, so most held pushes go alone and few reads hold several lines (the link's
  tests feed coalesced lines directly). A robot whose stack also delays its ACKs
  holds small writes for 40 ms or more, which ``--vplus-hold-ms 40`` models, and
  then most held pushes go with the next line. The cut points and holds are drawn
  from a seeded generator in the order lines are sent, so in real time, where a
  timer or a line may take a held push first, the pieces differ between runs.
* **Requests as one V+ string.** A request longer than
  :data:`~drivers.socket.tokens.MAX_REQUEST_BYTES` (128) bytes with its newline is
  refused ``oversized``.

Everything else (the session, the limits, the replies) is the normal server's.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import random
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from hil_bench.errors import ConfigError

from .messages import Ack, Challenge, Err, Message, State, Welcome
from .protocol import encode
from .tokens import MAX_REQUEST_BYTES, MAX_SEQ, NONFINITE, MessageError

__all__ = [
    "FRAGMENT_PAUSE_S",
    "HOLD_PROBABILITY",
    "HOLD_S",
    "MAX_DECIMALS",
    "MAX_HOLD_S",
    "Fragmenter",
    "VplusDialect",
    "real",
]

MAX_DECIMALS = 12
"""Most decimals a number is written with (a float32 has 7 significant digits, so every
magnitude from 1e-5 up keeps all of them)."""
FRAGMENT_PAUSE_S = 1e-4
"""Pause between the pieces of one line, s: the controller wakes between them."""
HOLD_PROBABILITY = 0.2
"""Chance that a pushed STATE is held back (sent with the next line, or alone after
:data:`HOLD_S`)."""
HOLD_S = 2e-3
"""Longest a held push waits for the next line, s."""
MAX_HOLD_S = 1.0
"""Longest hold a dialect accepts, s (a push held longer is a lost link, not a slow one)."""

_M = TypeVar("_M", bound=Message)


def real(value: float) -> str:
    """``value`` as a V+ REAL writes it: rounded to float32, then the shortest plain
    decimal that reads back to that float32, at most :data:`MAX_DECIMALS` decimals
    (``-0`` for a negative zero)."""
    with np.errstate(over="ignore"):
        single = np.float32(value)
    if not math.isfinite(single):
        raise MessageError(NONFINITE, f"cannot send {value!r} as a single-precision number")
    return np.format_float_positional(single, unique=True, trim="-", precision=MAX_DECIMALS)


def _int(value: int) -> int:
    """An integer as a V+ REAL holds it (exact for abs(value) <= 2**24)."""
    return int(np.float32(value))


def _rounded(message: _M) -> _M:
    """``message`` with its integers as REALs hold them (the floats are rounded as written)."""
    if isinstance(message, State):
        return dataclasses.replace(
            message,
            re=_int(message.re),
            status=_int(message.status),
            applied_seq=_int(message.applied_seq),
        )
    if isinstance(message, Ack | Err | Welcome | Challenge):
        return dataclasses.replace(message, re=_int(message.re))
    return message


@dataclass(frozen=True, slots=True)
class VplusDialect:
    """What a V+ robot side's lines look like (see the module's text).

    Args:
        seq_start: the server's first message seq on each connection (0 .. 16,777,215;
            16777000 crosses the wrap within a few hundred messages).
        seed: seeds each connection's cut points and holds (with its connection number).
        hold_s: longest a held push waits for the next line, s (0 .. :data:`MAX_HOLD_S`).
    """

    seq_start: int = 0
    seed: int = 0
    hold_s: float = HOLD_S
    #: longest request read, newline included, bytes (one V+ string)
    max_request_bytes: int = MAX_REQUEST_BYTES

    def __post_init__(self) -> None:
        if not 0 <= self.seq_start <= MAX_SEQ:
            raise ConfigError(f"vplus seq_start = {self.seq_start}: must be in 0..{MAX_SEQ}")
        if not 0.0 <= self.hold_s <= MAX_HOLD_S:  # (NaN fails too)
            raise ConfigError(
                f"vplus hold = {self.hold_s * 1e3:g} ms: must be in 0..{MAX_HOLD_S * 1e3:g} ms"
            )

    @property
    def description(self) -> str:
        """One line for the user."""
        return (
            f"robot dialect vplus: float32 numbers, CR LF, lines in fragments, pushes held "
            f"up to {self.hold_s * 1e3:g} ms, requests of at most {self.max_request_bytes} "
            f"bytes, seqs from {self.seq_start} modulo 2^24"
        )

    def encode(self, message: Message) -> bytes:
        """``message`` as a V+ robot writes it: float32 numbers, CR LF; raises
        :class:`MessageError` as :func:`~drivers.socket.protocol.encode` does."""
        line = encode(_rounded(message), real)
        return line[:-1] + b"\r\n"

    def fragmenter(self, connection: int) -> Fragmenter:
        """The cutter of connection number ``connection``'s outgoing lines."""
        return Fragmenter(random.Random(f"vplus {self.seed} {connection}"))


class Fragmenter:
    """Cuts one connection's outgoing lines into pieces and sometimes holds a push back.

    Args:
        rng: the cut points and holds (seeded: the same pieces for the same sequence of
            lines, holds and releases).
        hold_probability: chance that a push is held back for the next line.
    """

    def __init__(self, rng: random.Random, hold_probability: float = HOLD_PROBABILITY) -> None:
        self._rng = rng
        self.hold_probability = hold_probability
        self._held = b""
        #: pushes held back (sent with the next line, or alone by :meth:`release`)
        self.held = 0
        #: held pushes that no line came for in time, sent alone
        self.released = 0

    def pieces(self, data: bytes, *, push: bool) -> list[bytes]:
        """The pieces to send now for the line ``data`` (after a held one, if any); none
        when ``data`` is a ``push`` held back (then :attr:`held` counts it: pass that
        count to :meth:`release` once the hold's time is up)."""
        held, self._held = self._held, b""
        if push and not held and self._rng.random() < self.hold_probability:
            self._held = data
            self.held += 1
            return []
        return self._cut(held + data)

    def release(self, hold: int) -> list[bytes]:
        """The pieces of hold number ``hold`` (:attr:`held` when it was held) if it is
        still held, to be sent alone; none if a line has taken it along already."""
        if not self._held or hold != self.held:
            return []
        data, self._held = self._held, b""
        self.released += 1
        return self._cut(data)

    def _cut(self, data: bytes) -> list[bytes]:
        cuts = min(self._rng.randint(1, 2), len(data) - 1)
        points = sorted(self._rng.sample(range(1, len(data)), cuts))
        bounds = [0, *points, len(data)]
        return [data[a:b] for a, b in itertools.pairwise(bounds)]
