"""A recording's work in a child process, so that its Python never holds this process's GIL.

A real-time loop (the run's, the plant server's servo cycle) hands its recording a
batch every 0.25 s. Converting a batch for rerun takes 7-10 ms of Python; on a thread
that holds the GIL for as long, and a tick that wakes meanwhile waits for it
(docs/viewing.md). :class:`WorkProcess` builds the work object in a child process and
sends it each call, pickled, from a sender thread: the caller only queues (it never
blocks), and the sender holds the GIL for the pickling alone (about 40 us for a batch
of 13 log rows; frames travel out of band, not copied) while the child does the rest.
:class:`LocalWork` has the same interface and runs the work in this process (a
lockstep run, whose loop never waits, records on its own thread).

A work object has methods that take the calls, and a ``close(failure, *args)`` that
returns a :class:`WorkResult`. Both runners run the calls in order; a call that raises
(or, in the child, does not pickle) stops the recording (the calls after it are
dropped) and its one-line reason is handed to the work's close, which still runs (to
keep what was recorded). The child runs in a session of its own and takes no ^C,
SIGTERM or SIGHUP (the caller decides when the recording ends, also when a terminal or
a service manager signals them all); when the caller dies without closing it (its
requests end), it closes the work, so a killed run's recording holds every batch that
was sent. A child that falls :data:`MAX_QUEUED_CALLS` calls behind, or takes more than
:data:`CLOSE_TIMEOUT_S` in all to take the rest and close, stops the recording (said at
the close; the second is killed).

The wire (both ways): a head (``!II``: the pickle's length, the number of out-of-band
buffers; then ``!Q`` per buffer: its length), the protocol-5 pickle, the buffers.
Requests come on the child's stdin: ``("open", factory, kwargs)``, ``("call", name,
args)``, ``("close", args)``; replies go to the file descriptor named on its command
line: ``("ready", None)`` or ``("error", why)`` to the open, ``("closed", WorkResult)``
to the close. The child's stdout goes nowhere (a library that prints there cannot
corrupt the replies).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Final, Protocol

import hil_bench
from hil_bench.errors import ConfigError

__all__ = [
    "START_TIMEOUT_S",
    "WORK_NICENESS",
    "LocalWork",
    "Work",
    "WorkProcess",
    "WorkResult",
    "WorkRunner",
]

START_TIMEOUT_S: Final = 60.0
"""How long, s, a child may take to import and open its work (1.5 s on a quiet machine here)."""

CLOSE_TIMEOUT_S: Final = 120.0
"""How long, s, the child may take, in all, to take the calls queued and close its work."""

MAX_QUEUED_CALLS: Final = 64
"""Calls queued for the child at most (16 s of batches): past it, the child is taken to
have fallen behind, and the recording stops (said at the close) rather than grow the
caller's memory without bound."""

_HEAD: Final = struct.Struct("!II")  # the pickle's length, the number of buffers
_SIZE: Final = struct.Struct("!Q")  # one out-of-band buffer's length

WORK_NICENESS: Final = 10
"""The child's niceness above its parent's: the recording gives way to the loop it records
(its threads, rerun's encoder and writer among them, inherit it)."""

_BOOT: Final = (
    "import os, signal, sys\n"
    "for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):\n"
    "    signal.signal(s, lambda *_: None)\n"
    f"os.nice({WORK_NICENESS})\n"
    "sys.path.insert(0, {here!r})\n"
    "from hil_bench.runner.work_process import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)
"""The child's start: from here on it takes no ^C, SIGTERM or SIGHUP (a handler that
does nothing, not an ignore, which a viewer it spawns would inherit; it runs in its own
session, so a terminal's ^C and hang-up never reach it anyway), lowers its priority by
:data:`WORK_NICENESS` before any thread starts, imports the caller's hil-bench first,
and serves."""


@dataclass(frozen=True)
class WorkResult:
    """What a work did, told at its close.

    Attributes:
        failure: why it stopped early (one line), or None.
        counts: what it wrote, by name (``frames_saved``, ``reports``).
    """

    failure: str | None = None
    counts: Mapping[str, int] = field(default_factory=dict)


class Work(Protocol):
    """A recording's work: its calls are its methods (by name), then :meth:`close`."""

    def close(self, failure: str | None, *args: Any) -> WorkResult:
        """Finish (flush, close the files) and say what was done; ``failure``: why a
        call raised (the calls after it were dropped), or None."""
        ...


def _failure(exc: Exception) -> str:
    """A call's exception as the one line a recording's failure says."""
    return f"{type(exc).__name__}: {exc}"


class WorkRunner(Protocol):
    """Where a work runs: :class:`LocalWork` or :class:`WorkProcess`."""

    def call(self, name: str, *args: Any) -> None:
        """Have the work run its method ``name`` on ``args`` (in order; never raises)."""
        ...

    def close(self, *args: Any) -> WorkResult:
        """Run the calls made so far, then the work's ``close(failure, *args)``; idempotent."""
        ...


class LocalWork:
    """A work run in this process, each call at once on the caller's thread."""

    def __init__(self, work: Work) -> None:
        self._work: Work | None = work
        self._result = WorkResult()
        self._failure: str | None = None  # why a call raised (the calls after it are dropped)

    def call(self, name: str, *args: Any) -> None:
        """Run the work's ``name(*args)`` now (dropped once a call has raised)."""
        if self._work is None or self._failure is not None:
            return
        try:
            getattr(self._work, name)(*args)
        except Exception as exc:  # a recording must never take the run down: said at close
            self._failure = _failure(exc)

    def close(self, *args: Any) -> WorkResult:
        """The work's ``close(failure, *args)`` (once; later closes return its result)."""
        work, self._work = self._work, None
        if work is not None:
            self._result = WorkResult(self._failure)  # (what a close that raises leaves)
            self._result = work.close(self._failure, *args)
        return self._result


def _pack(message: object) -> list[bytes | memoryview]:
    """``message`` as the wire's pieces: its head, its pickle, its out-of-band buffers.

    Arrays (the frames) travel as protocol-5 out-of-band buffers: not copied into the
    pickle while the GIL is held, written from where they are (the write releases it).
    """
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(message, protocol=5, buffer_callback=buffers.append)
    raws = [buffer.raw() for buffer in buffers]
    head = _HEAD.pack(len(data), len(raws)) + b"".join(_SIZE.pack(r.nbytes) for r in raws)
    return [head, data, *raws]


def _send(stream: IO[bytes], message: object) -> None:
    for piece in _pack(message):
        stream.write(piece)
    stream.flush()


def _read_exact(stream: IO[bytes], size: int) -> bytearray | None:
    """``size`` bytes of ``stream``, or None where it ends first."""
    data = bytearray(size)
    view, got = memoryview(data), 0
    while got < size:
        n = stream.readinto(view[got:])  # type: ignore[attr-defined]
        if not n:
            return None
        got += n
    return data


class _GarbledError(Exception):
    """A whole message arrived that could not be unpickled (the stream stays in step)."""


def _receive(stream: IO[bytes]) -> Any:
    """The next message, or None at the end of the stream (a cut message is an end).

    Raises:
        _GarbledError: a whole message that did not unpickle (its one line).
    """
    head = _read_exact(stream, _HEAD.size)
    if head is None:
        return None
    size, count = _HEAD.unpack(head)
    sizes = _read_exact(stream, _SIZE.size * count)
    data = _read_exact(stream, size)
    if sizes is None or data is None:
        return None
    buffers = []
    for k in range(count):
        buffer = _read_exact(stream, _SIZE.unpack_from(sizes, _SIZE.size * k)[0])
        if buffer is None:
            return None
        buffers.append(buffer)
    try:  # (our own parent's or child's messages, over a pipe)
        return pickle.loads(data, buffers=buffers)
    except Exception as exc:
        raise _GarbledError(f"a message could not be read: {_failure(exc)}") from None


def _receive_within(stream: IO[bytes], timeout_s: float) -> Any:
    """The next reply on ``stream`` (unbuffered), or None at its end.

    Raises:
        TimeoutError: none came within ``timeout_s``.
        _GarbledError: the reply did not unpickle.
    """
    ready, _, _ = select.select([stream.fileno()], [], [], timeout_s)
    if not ready:
        raise TimeoutError
    return _receive(stream)


def _joined(*failures: str | None) -> str | None:
    """The failures that happened, in order, as one line (None: none)."""
    said = [f for f in failures if f]
    return "; then ".join(said) if said else None


class WorkProcess:
    """A work built and run in a child process; the caller's calls are queued to a thread.

    Args:
        factory: what builds the work in the child (a class or function, pickled by its
            import path), called with ``kwargs`` (picklable).
        name: the sender thread's name.
        start_timeout_s: how long, s, the child may take to import and open the work.

    Raises:
        ConfigError: the work could not be opened in the child (its one-line reason), or
            the child did not start (one line).
    """

    def __init__(
        self,
        factory: Callable[..., Work],
        kwargs: Mapping[str, Any],
        *,
        name: str,
        start_timeout_s: float = START_TIMEOUT_S,
    ) -> None:
        reply_r, reply_w = os.pipe()
        # the child imports this hil-bench, wherever the caller found it (first on its
        # path), in a session of its own (no terminal's ^C or hang-up reaches it)
        here = str(Path(hil_bench.__file__).resolve().parents[1])
        try:
            self._child = subprocess.Popen(
                [sys.executable, "-c", _BOOT.format(here=here), str(reply_w)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                pass_fds=(reply_w,),
                start_new_session=True,
            )
        except OSError as exc:
            os.close(reply_r)
            raise ConfigError(f"the recording process could not start: {exc}") from None
        finally:
            os.close(reply_w)
        self._replies = os.fdopen(reply_r, "rb", buffering=0)
        assert self._child.stdin is not None
        self._requests: IO[bytes] = self._child.stdin
        self._result: WorkResult | None = None
        self._lost: str | None = None  # not None: the child can no longer be reached
        self._failure: str | None = None  # a call that could not be sent (its one line)
        self._behind: str | None = None  # the child fell behind: calls since are dropped
        try:
            _send(self._requests, ("open", factory, dict(kwargs)))
            reply = _receive_within(self._replies, start_timeout_s)
        except TimeoutError:
            reply = ("error", f"the recording process did not start within {start_timeout_s:g} s")
        except (OSError, _GarbledError):
            reply = None
        except BaseException:
            self._end_child()
            raise
        if reply is None or reply[0] != "ready":
            self._end_child()
            why = reply[1] if reply is not None else self._why_ended("as it started")
            raise ConfigError(why)
        # (the requests' one writer from here on: the sender thread; the close is its last)
        self._queue: deque[tuple[Any, ...] | None] = deque()
        self._wake = threading.Condition()
        self._stopping = False
        self._sender: threading.Thread | None = threading.Thread(
            target=self._send_queued, name=name, daemon=True
        )
        self._sender.start()

    def call(self, name: str, *args: Any) -> None:
        """Queue the work's ``name(*args)`` for the child (never blocks on the child)."""
        with self._wake:
            if self._stopping or self._behind is not None:
                return
            if len(self._queue) >= MAX_QUEUED_CALLS:  # (what is queued still goes)
                self._behind = (
                    f"the recording process fell {MAX_QUEUED_CALLS} calls behind; "
                    "the rest was dropped"
                )
                return
            self._queue.append(("call", name, args))
            self._wake.notify()

    def _send_queued(self) -> None:
        while True:
            with self._wake:
                while not self._queue:
                    self._wake.wait()
                item = self._queue.popleft()
            if item is None:
                return
            closing = item[0] == "close"
            if self._lost is not None or (self._failure is not None and not closing):
                continue  # the child is gone, or a call could not be sent: drop the rest
            try:
                pieces = _pack(item)
            except Exception as exc:  # a batch that does not pickle: said at the close
                self._failure = self._failure or _failure(exc)
                if closing:  # (the close's own arguments: close without them)
                    pieces = _pack(("close", ()))
                else:
                    continue
            try:
                for piece in pieces:
                    self._requests.write(piece)
                self._requests.flush()
            except (OSError, ValueError):  # the child died (a broken pipe): said at the close
                if self._lost is None:
                    self._lost = ""
            if closing:
                return

    def close(self, *args: Any) -> WorkResult:
        """Send the calls queued, have the child close its work with ``args`` and end;
        its result, or a failure saying why the child could not say it. A second close
        (after the first returned) returns the same result."""
        if self._result is not None:
            return self._result
        deadline_s = time.monotonic() + CLOSE_TIMEOUT_S
        reply = None
        try:
            self._stop_sender(("close", args), deadline_s)
            if self._lost is None:
                try:
                    left_s = max(0.0, deadline_s - time.monotonic())
                    reply = _receive_within(self._replies, left_s)
                except TimeoutError:
                    self._lost = f"the recording process did not close within {CLOSE_TIMEOUT_S:g} s"
                except (OSError, _GarbledError):
                    pass  # (the child is gone, or its reply unreadable: said below)
        finally:  # (also when interrupted: the child is ended, the result settled)
            self._end_child()
            if reply is not None and reply[0] == "closed" and isinstance(reply[1], WorkResult):
                result: WorkResult = reply[1]
                failure = _joined(self._failure, self._behind, result.failure)
                self._result = WorkResult(failure, result.counts)
            else:  # ("" lost: the child died; say how)
                lost = self._lost or self._why_ended("early")
                self._result = WorkResult(_joined(self._failure, self._behind, lost))
        return self._result

    def _stop_sender(
        self, last: tuple[Any, ...] | None = None, deadline_s: float | None = None
    ) -> None:
        """Send what is queued and then ``last`` (the close, or nothing), then end the
        sender thread (later calls are dropped); a child that has not taken it all by
        ``deadline_s`` (monotonic; default :data:`CLOSE_TIMEOUT_S` from now) is killed."""
        sender = self._sender
        if sender is None:
            return
        with self._wake:
            if not self._stopping:
                self._stopping = True
                self._queue.append(last)
                self._wake.notify()
        if deadline_s is None:
            deadline_s = time.monotonic() + CLOSE_TIMEOUT_S
        sender.join(max(0.0, deadline_s - time.monotonic()))
        if sender.is_alive():  # blocked on a full pipe: the child reads nothing
            self._lost = f"the recording process took its batches for over {CLOSE_TIMEOUT_S:g} s"
            self._child.kill()
            sender.join()
        self._sender = None

    def _why_ended(self, when: str) -> str:
        """Why the child ended ``when`` (after :meth:`_end_child`): its exit status."""
        code = self._child.returncode
        signalled = code is not None and code < 0
        how = f"killed by signal {-code}" if signalled else f"exit status {code}"
        return f"the recording process ended {when} ({how})"

    def _end_child(self) -> None:
        with contextlib.suppress(OSError):  # (a broken pipe: the child is gone)
            self._requests.close()
        try:
            self._child.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._child.kill()
            self._child.wait()
        self._replies.close()


# ----- the child ------------------------------------------------------------------------
def _serve(requests: IO[bytes], replies: IO[bytes]) -> None:
    try:
        message = _receive(requests)
    except _GarbledError as exc:
        _send(replies, ("error", str(exc)))
        return
    if message is None or message[0] != "open":
        return
    _, factory, kwargs = message
    try:
        work = factory(**kwargs)
    except Exception as exc:  # (the work's own ConfigError says why in one line)
        _send(replies, ("error", str(exc) if isinstance(exc, ConfigError) else _failure(exc)))
        return
    _send(replies, ("ready", None))
    failure: str | None = None
    while True:
        try:
            message = _receive(requests)
        except _GarbledError as exc:  # (dropped; the stream stays in step)
            failure = failure or str(exc)
            continue
        if message is None or message[0] == "close":
            args = () if message is None else message[1]
            try:
                result = work.close(failure, *args)
            except Exception as exc:
                closing = f"the recording could not be closed: {_failure(exc)}"
                result = WorkResult(_joined(failure, closing))
            if message is not None:  # (None: the caller died without closing; kept anyway)
                _send(replies, ("closed", result))
            return
        if failure is None:
            _, name, args = message
            try:
                getattr(work, name)(*args)
            except Exception as exc:  # stops the recording: said at the close
                failure = _failure(exc)


def main(argv: list[str]) -> int:
    """The child: serve one work, requests on stdin, replies to the fd ``argv[0]``."""
    reply_fd = int(argv[0])
    os.set_inheritable(reply_fd, False)  # (a viewer it spawns must not hold the replies open)
    with os.fdopen(reply_fd, "wb") as replies:
        _serve(sys.stdin.buffer, replies)
    return 0
