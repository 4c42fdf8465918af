"""Real-time scheduling of the loop's thread: SCHED_FIFO, CPU affinity, timer slack.

Each is optional and Linux-only, applied to the calling thread for a ``with`` block and
undone after it. What was asked for and is not permitted is refused in one line that
says what to change (:class:`ConfigError`): a run with other scheduling than it asked
for would measure something else. ``scenario.run.realtime`` asks for them; the run
applies them only in real time, and ``meta.json`` records what held
(:func:`scheduled`'s dict).

* ``fifo_priority`` (1-99): ``SCHED_FIFO`` at that priority. It needs root,
  ``CAP_SYS_NICE`` or an ``rtprio`` limit (``/etc/security/limits.conf``). A FIFO
  thread that spins keeps its core from every normal thread; Linux's RT throttling
  (``kernel.sched_rt_runtime_us``, 95 % by default) leaves the rest 5 %.
* ``cpus``: the CPUs the thread may run on (``sched_setaffinity``).
* ``timerslack_ns``: how much the kernel may delay a sleep's wake-up to batch timers
  (``prctl(PR_SET_TIMERSLACK)``; 50 000 ns for a normal thread, ignored under FIFO).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from hil_bench.errors import ConfigError

__all__ = [
    "SCENARIO_NAMES",
    "SchedulingRequest",
    "is_realtime_thread",
    "normally_scheduled",
    "scheduled",
    "share_the_cpu",
]

_PR_SET_TIMERSLACK = 29
_PR_GET_TIMERSLACK = 30
#: how a scenario names each option (a command line names them its own way)
SCENARIO_NAMES = {
    "fifo_priority": "run.realtime.fifo_priority",
    "cpus": "run.realtime.cpus",
    "timerslack_ns": "run.realtime.timerslack_ns",
}


@dataclass(frozen=True)
class SchedulingRequest:
    """What the loop's thread asks for (``None``: leave as it is)."""

    fifo_priority: int | None = None
    cpus: Sequence[int] | None = None
    timerslack_ns: int | None = None

    @property
    def empty(self) -> bool:
        """Nothing asked for."""
        return self.fifo_priority is None and self.cpus is None and self.timerslack_ns is None


def _libc() -> Any:
    return ctypes.CDLL(None, use_errno=True)


def _timerslack_ns() -> int | None:
    if not sys.platform.startswith("linux"):
        return None
    return int(_libc().prctl(_PR_GET_TIMERSLACK, 0, 0, 0, 0))


def _set_timerslack_ns(value: int) -> None:
    if _libc().prctl(_PR_SET_TIMERSLACK, value, 0, 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, os.strerror(err))


def _policy_name(policy: int) -> str:
    names = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR") if hasattr(os, n)}
    return names.get(policy, str(policy))


@contextlib.contextmanager
def scheduled(
    request: SchedulingRequest, names: dict[str, str] | None = None
) -> Iterator[dict[str, Any]]:
    """Apply ``request`` to the calling thread for the block (threads it starts there
    inherit it); yields what holds in it (policy, priority, CPUs, timer slack) for
    ``meta.json``; undoes it after. ``names``: how a refusal names each option (by
    default the scenario's, :data:`SCENARIO_NAMES`)."""
    named = SCENARIO_NAMES if names is None else names
    undo: list[Any] = []
    try:
        if not request.empty and not sys.platform.startswith("linux"):
            asked = [n for f, n in named.items() if getattr(request, f) is not None]
            raise ConfigError(f"{', '.join(asked)}: real-time scheduling options need Linux")
        if request.timerslack_ns is not None:
            before = _timerslack_ns()
            try:
                _set_timerslack_ns(request.timerslack_ns)
                if _timerslack_ns() != request.timerslack_ns:
                    raise OSError(0, f"the kernel kept {_timerslack_ns()} ns")
            except OSError as exc:
                raise ConfigError(
                    f"{named['timerslack_ns']} = {request.timerslack_ns}: not permitted here "
                    f"({exc.strerror})"
                ) from None
            undo.append(lambda: _set_timerslack_ns(before or 50_000))
        if request.cpus is not None:
            before_cpus = os.sched_getaffinity(0)
            try:
                if not set(request.cpus) <= before_cpus:  # (Linux would narrow it silently)
                    raise OSError(0, f"CPU {sorted(set(request.cpus) - before_cpus)} not allowed")
                os.sched_setaffinity(0, set(request.cpus))
            except OSError as exc:
                raise ConfigError(
                    f"{named['cpus']} = {list(request.cpus)}: not permitted here "
                    f"({exc.strerror}); "
                    f"this process may use CPUs {sorted(before_cpus)}"
                ) from None
            undo.append(lambda: os.sched_setaffinity(0, before_cpus))
        if request.fifo_priority is not None:
            before_policy, before_param = os.sched_getscheduler(0), os.sched_getparam(0)
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(request.fifo_priority))
            except OSError as exc:
                raise ConfigError(
                    f"{named['fifo_priority']} = {request.fifo_priority}: SCHED_FIFO is not "
                    f"permitted here ({exc.strerror}): run as root, with CAP_SYS_NICE, or with "
                    "an rtprio limit in /etc/security/limits.conf (docs/loop.md)"
                ) from None
            undo.append(lambda: os.sched_setscheduler(0, before_policy, before_param))
        yield _holding()
    finally:
        for step in reversed(undo):
            with contextlib.suppress(OSError):
                step()


def _holding() -> dict[str, Any]:
    """The calling thread's scheduling now."""
    if not sys.platform.startswith("linux"):
        return {"policy": "unknown"}
    return {
        "policy": _policy_name(os.sched_getscheduler(0)),
        "priority": os.sched_getparam(0).sched_priority,
        "cpus": sorted(os.sched_getaffinity(0)),
        "timerslack_ns": _timerslack_ns(),
    }


def _realtime_policy() -> tuple[int, os.sched_param] | None:
    """The calling thread's policy and parameters if they are ``SCHED_FIFO`` or
    ``SCHED_RR`` (the ``SCHED_RESET_ON_FORK`` flag ignored); None otherwise, and where
    the OS has no such policies."""
    get = getattr(os, "sched_getscheduler", None)
    if get is None:
        return None
    try:
        policy = get(0) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)
        if policy not in (os.SCHED_FIFO, os.SCHED_RR):
            return None
        return policy, os.sched_getparam(0)
    except OSError:
        return None


def is_realtime_thread() -> bool:
    """Whether the calling thread runs ``SCHED_FIFO`` or ``SCHED_RR``."""
    return _realtime_policy() is not None


def share_the_cpu() -> None:
    """Put the calling thread back to normal scheduling (``SCHED_OTHER``) if it inherited
    a real-time policy: work that gives way to the command path (drawing and sending
    frames) calls it, so a FIFO server's picture never outranks its commands. A thread
    at ``SCHED_BATCH`` or ``SCHED_IDLE`` is left as it is."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError):
        if is_realtime_thread():
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


@contextlib.contextmanager
def normally_scheduled() -> Iterator[None]:
    """Run the block at normal scheduling, then put the calling thread's real-time policy
    back: a process started in it (a render child) starts normal, every thread of it
    included, rather than inheriting a real-time policy until it could drop it. A
    policy that cannot be put back is an OSError (the block's caller set it)."""
    held = _realtime_policy()
    if held is None:
        yield
        return
    share_the_cpu()
    try:
        yield
    finally:
        os.sched_setscheduler(0, *held)
