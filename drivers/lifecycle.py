"""The driver lifecycle: its states, the transitions between them and their hooks.

After ros2_control's hardware components and their ``on_error``::

    UNCONFIGURED --configure()--> INACTIVE --activate()--> ACTIVE
                                  INACTIVE <--deactivate()-- ACTIVE
    a hook raised (configure, activate, deactivate, read, write, advance) --> ERROR
                                  INACTIVE <--deactivate()-- ERROR (if its hook succeeds)
    any state --close()--> CLOSED   (deactivates first if ACTIVE or ERROR; idempotent)

:class:`DriverLifecycle` is the part of :class:`~drivers.base.Driver` that moves
between the states: ``configure``, ``activate``, ``deactivate``, ``close`` and
``with driver:`` each check the state they start from (a refusal is a
:class:`LifecycleError` naming the state, in ERROR with its cause
(:attr:`DriverLifecycle.error`), and changes no state) and call their hook
(``_configure``, ``_activate``, ``_deactivate``, ``_close``; no-ops by default).
Any exception out of a hook enters ERROR; from ERROR only ``deactivate()`` (if its
hook succeeds) and ``close()`` lead out. The per-tick rules (``read``, ``write``,
``advance``) are :mod:`drivers.base`'s.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from enum import Enum
from types import TracebackType
from typing import ParamSpec, TypeVar

from hil_bench.errors import LifecycleError

__all__ = ["DriverLifecycle", "DriverState"]

_L = TypeVar("_L", bound="DriverLifecycle")
_P = ParamSpec("_P")
_T = TypeVar("_T")


class DriverState(Enum):
    """Where a driver is in its lifecycle."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    ERROR = "error"
    CLOSED = "closed"


class DriverLifecycle:
    """A driver's state and its transitions (the base of :class:`~drivers.base.Driver`)."""

    #: short name used in messages (:class:`~drivers.base.Driver` sets it)
    name: str

    def __init__(self) -> None:
        self._state = DriverState.UNCONFIGURED
        self._configured = False  # _configure succeeded: _deactivate and _close may run
        self._error: BaseException | None = None
        self._refused = 0  # calls refused by the rules (the lifecycle's and the per-tick ones)
        self._errors = 0  # exceptions raised by the hooks

    @property
    def state(self) -> DriverState:
        """The current lifecycle state."""
        return self._state

    @property
    def error(self) -> BaseException | None:
        """The hook error that put the driver in ERROR; None in any other state."""
        return self._error if self._state is DriverState.ERROR else None

    # -- transitions -----------------------------------------------------------------------

    def configure(self) -> None:
        """UNCONFIGURED -> INACTIVE: open the link; state becomes readable.

        If the hook raises: ERROR, from which only ``close()`` (no hook runs) leads.
        """
        self._require("configure", (DriverState.UNCONFIGURED,))
        self._call_hook(self._configure)
        self._configured = True
        self._state = DriverState.INACTIVE

    def activate(self) -> None:
        """INACTIVE -> ACTIVE: commands are accepted from now on (ERROR if the hook raises)."""
        self._require("activate", (DriverState.INACTIVE,))
        self._call_hook(self._activate)
        self._state = DriverState.ACTIVE

    def deactivate(self) -> None:
        """ACTIVE or ERROR -> INACTIVE: command zero velocity, refuse further commands.

        INACTIVE only if the hook succeeds, else ERROR (never ACTIVE after being
        told to stop): from ERROR this is the recovery. LifecycleError in any other
        state, or in ERROR after a failed configure (nothing to deactivate).
        """
        self._require("deactivate", (DriverState.ACTIVE, DriverState.ERROR))
        if not self._configured:
            self._refused += 1
            raise LifecycleError(f"{self.name}: deactivate() after a failed configure: close() it")
        self._call_hook(self._deactivate)
        self._state = DriverState.INACTIVE

    def close(self) -> None:
        """Any state -> CLOSED; runs ``_deactivate`` first if ACTIVE or ERROR. Safe twice.

        Both hooks run only if configure succeeded. CLOSED even if a hook raises;
        the first error is re-raised after both hooks ran.
        """
        if self._state is DriverState.CLOSED:
            return
        first_error: BaseException | None = None
        stop = self._state in (DriverState.ACTIVE, DriverState.ERROR)
        try:
            if stop and self._configured:
                self._call_hook(self._deactivate)
        except Exception as exc:  # re-raised below, after _close ran
            first_error = exc
        self._state = DriverState.CLOSED
        try:
            if self._configured:
                self._call_hook(self._close)
        except Exception as exc:
            first_error = first_error or exc
        if first_error is not None:
            raise first_error

    def __enter__(self: _L) -> _L:
        """Configure and activate as needed; if either raises, close and re-raise."""
        try:
            if self._state is DriverState.UNCONFIGURED:
                self.configure()
            if self._state is DriverState.INACTIVE:
                self.activate()
        except BaseException:
            with contextlib.suppress(Exception):  # the first error is the one to see
                self.close()
            raise
        self._require("enter", (DriverState.ACTIVE,))
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- hooks -----------------------------------------------------------------------------------

    def _configure(self) -> None:
        """Open the link (connect, load the plant); if it raises, release what it opened."""
        return None

    def _activate(self) -> None:
        """Enable motion (power on, enable). Default: nothing."""
        return None

    def _deactivate(self) -> None:
        """Command zero velocity and disable motion. Default: nothing."""
        return None

    def _close(self) -> None:
        """Release every resource. Called once, only if configure succeeded."""
        return None

    # -- helpers ---------------------------------------------------------------------------------

    def _require(self, operation: str, allowed: tuple[DriverState, ...]) -> None:
        if self._state not in allowed:
            self._refused += 1
            wanted = " or ".join(s.name for s in allowed)
            why = ""
            if self._state is DriverState.ERROR and self._error is not None:
                cause = self._error
                why = f" ({type(cause).__name__}: {cause}); deactivate() or close() it"
            raise LifecycleError(
                f"{self.name}: {operation}() needs state {wanted}, "
                f"driver is {self._state.name}{why}"
            )

    def _fail(self, exc: BaseException) -> None:
        """A hook raised ``exc``: count it; the driver is in ERROR (unless CLOSED)."""
        self._errors += 1
        if self._state is not DriverState.CLOSED:
            self._state = DriverState.ERROR
            self._error = exc

    def _call_hook(self, hook: Callable[_P, _T], *args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return hook(*args, **kwargs)
        except BaseException as exc:
            self._fail(exc)
            raise
