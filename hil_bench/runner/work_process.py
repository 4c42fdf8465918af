"""A recording's work in a child process, so that its Python never holds this process's GIL.

A real-time loop (the run's, the plant server's servo cycle) hands its recording a
batch every 0.25 s. Converting a batch for rerun takes 7-10 ms of Python; on a thread
that holds the GIL for as long, and a tick that wakes meanwhile waits for it
(docs/viewing.md). :class:`WorkProcess` builds the work object in a child process
(``python -m hil_bench.runner.work_process``) and sends it each call, pickled, from a
sender thread: the caller only queues (it never blocks), and the sender holds the GIL
for the pickling alone (tens of us a batch) while the child does the rest on the other
core. :class:`LocalWork` has the same interface and runs the work in this process (a
lockstep run, whose loop never waits, records on its own thread).

A work object has methods that take the calls, and a ``close(failure, *args)`` that
returns a :class:`WorkResult`. Both runners run the calls in order; a call that raises
stops the recording (the calls after it are dropped) and its one-line reason is handed
to the work's close, which still runs (to keep what was recorded). The child ignores
SIGINT (the caller decides when the recording ends) and, when the caller dies without
closing it (its requests end), closes the work, so a killed run's recording holds every
batch that was sent.

The wire (both ways): a 4-byte big-endian length, then a pickle. Requests come on the
child's stdin: ``("open", factory, kwargs)``, ``("call", name, args)``, ``("close",
args)``; replies go to the file descriptor named on its command line: ``("ready",
None)`` or ``("error", why)`` to the open, ``("closed", WorkResult)`` to the close. The
child's stdout goes nowhere (a library that prints there cannot corrupt the replies).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Final, Protocol

import hil_bench
from hil_bench.errors import ConfigError

__all__ = ["START_TIMEOUT_S", "LocalWork", "Work", "WorkProcess", "WorkResult", "WorkRunner"]

START_TIMEOUT_S: Final = 60.0
"""How long, s, a child may take to import and open its work (1.5 s on a quiet machine here)."""

CLOSE_TIMEOUT_S: Final = 120.0
"""How long, s, the child may take to finish the calls queued and close its work."""

_LENGTH: Final = struct.Struct("!I")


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
        #: why a call raised (the calls after it are dropped), or None
        self.failure: str | None = None

    def call(self, name: str, *args: Any) -> None:
        """Run the work's ``name(*args)`` now (dropped once a call has raised)."""
        if self._work is None or self.failure is not None:
            return
        try:
            getattr(self._work, name)(*args)
        except Exception as exc:  # a recording must never take the run down: said at close
            self.failure = _failure(exc)

    def close(self, *args: Any) -> WorkResult:
        """The work's ``close(failure, *args)`` (once; later closes return its result)."""
        work, self._work = self._work, None
        if work is not None:
            self._result = work.close(self.failure, *args)
        return self._result


def _send(stream: IO[bytes], message: object) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_LENGTH.pack(len(data)) + data)
    stream.flush()


def _receive(stream: IO[bytes]) -> Any:
    """The next message, or None at the end of the stream (a cut message is an end)."""
    head = stream.read(_LENGTH.size)
    if len(head) < _LENGTH.size:
        return None
    (size,) = _LENGTH.unpack(head)
    data = stream.read(size)
    if len(data) < size:
        return None
    return pickle.loads(data)  # (our own parent's or child's messages, over a pipe)


def _receive_within(stream: IO[bytes], timeout_s: float) -> Any:
    """The next reply on ``stream``, or None at its end.

    Raises:
        TimeoutError: none came within ``timeout_s``.
    """
    ready, _, _ = select.select([stream.fileno()], [], [], timeout_s)
    if not ready:
        raise TimeoutError
    return _receive(stream)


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
        env = dict(os.environ)
        # the child imports this hil-bench, wherever the caller found it
        here = str(Path(hil_bench.__file__).resolve().parents[1])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (here, env.get("PYTHONPATH")) if p)
        try:
            self._child = subprocess.Popen(
                [sys.executable, "-m", __name__, str(reply_w)],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                pass_fds=(reply_w,),
                env=env,
            )
        except OSError as exc:
            os.close(reply_r)
            os.close(reply_w)
            raise ConfigError(f"the recording process could not start: {exc}") from None
        os.close(reply_w)
        self._replies = os.fdopen(reply_r, "rb")
        assert self._child.stdin is not None
        self._requests: IO[bytes] = self._child.stdin
        self._result: WorkResult | None = None
        self._lost: str | None = None  # not None: the child can no longer be reached
        try:
            _send(self._requests, ("open", factory, dict(kwargs)))
            reply = _receive_within(self._replies, start_timeout_s)
        except TimeoutError:
            reply = ("error", f"the recording process did not start within {start_timeout_s:g} s")
        except OSError:
            reply = None
        if reply is None or reply[0] != "ready":
            self._end_child()
            why = reply[1] if reply is not None else self._why_ended("as it started")
            raise ConfigError(why)
        # (the requests' one writer: the sender thread, then, once it ended, the close)
        self._queue: deque[tuple[str, tuple[Any, ...]] | None] = deque()
        self._wake = threading.Condition()
        self._sender: threading.Thread | None = threading.Thread(
            target=self._send_queued, name=name, daemon=True
        )
        self._sender.start()

    def call(self, name: str, *args: Any) -> None:
        """Queue the work's ``name(*args)`` for the child (never blocks on the child)."""
        with self._wake:
            if self._sender is None:
                return
            self._queue.append((name, args))
            self._wake.notify()

    def _send_queued(self) -> None:
        while True:
            with self._wake:
                while not self._queue:
                    self._wake.wait()
                item = self._queue.popleft()
            if item is None:
                return
            if self._lost is not None:
                continue  # the child is gone: drop the rest
            try:
                _send(self._requests, ("call", *item))
            except (OSError, ValueError):  # the child died (a broken pipe): said at the close
                self._lost = ""

    def close(self, *args: Any) -> WorkResult:
        """Send the calls queued, have the child close its work with ``args`` and end;
        its result, or a failure saying why the child could not say it. Idempotent."""
        if self._result is not None:
            return self._result
        self._stop_sender()
        reply = None
        if self._lost is None:
            try:
                _send(self._requests, ("close", args))
                reply = _receive_within(self._replies, CLOSE_TIMEOUT_S)
            except TimeoutError:
                self._lost = f"the recording process did not close within {CLOSE_TIMEOUT_S:g} s"
            except OSError:
                pass  # (the child is gone: said below)
        self._end_child()
        if reply is not None and reply[0] == "closed" and isinstance(reply[1], WorkResult):
            self._result = reply[1]
        else:
            self._result = WorkResult(self._lost or self._why_ended("early"))  # ("": gone)
        return self._result

    def _stop_sender(self) -> None:
        """Send what is queued, then end the sender thread (later calls are dropped)."""
        with self._wake:
            sender, self._sender = self._sender, None
            if sender is None:
                return
            self._queue.append(None)
            self._wake.notify()
        sender.join()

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
    message = _receive(requests)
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
        message = _receive(requests)
        if message is None or message[0] == "close":
            args = () if message is None else message[1]
            try:
                result = work.close(failure, *args)
            except Exception as exc:
                result = WorkResult(f"the recording could not be closed: {_failure(exc)}")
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
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller ends the recording, not ^C
    with os.fdopen(int(argv[0]), "wb") as replies:
        _serve(sys.stdin.buffer, replies)
    return 0


if __name__ == "__main__":  # (run as the module itself, so what it pickles names it)
    from hil_bench.runner.work_process import main as module_main

    sys.exit(module_main(sys.argv[1:]))
