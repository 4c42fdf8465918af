"""The driver base class: it owns the rules, a transport writes the hooks.

Lifecycle (after ros2_control's hardware components)::

    UNCONFIGURED --configure()--> INACTIVE --activate()--> ACTIVE
                                  INACTIVE <--deactivate()-- ACTIVE
    any state --close()--> CLOSED   (deactivates first if ACTIVE; idempotent)

* ``read()`` is allowed in INACTIVE and ACTIVE (the link is up, state readable);
* ``write()`` only in ACTIVE; anywhere else it raises :class:`LifecycleError`;
* ``advance(period_s)`` is allowed in INACTIVE and ACTIVE. A *lockstep* driver
  advances its plant by exactly ``period_s`` of plant time there; a real-time
  driver (plant runs on its own clock) leaves ``_advance`` a no-op. The loop
  calls it once per tick, after ``write``.

The base checks every transition and every message, and counts them in
:class:`DriverStats`: a command whose velocity is not finite, not three long,
or whose ``seq`` does not increase is refused with :class:`LimitError`. An
observation whose ``seq`` does not increase (a frozen camera, a duplicated or
reordered message) or whose stamp goes backwards is *stale*: the base counts it
in ``stats.stale`` and hands it on unchanged, so the controller can see it and
hold (it never computes a command from it; see ``hil_bench/runner/controller.py``)
and the timing report can count it; a stamp that is not a number is refused with
:class:`StaleDataError`. A subclass writes only the hooks
``_read`` and ``_write`` (required) and ``_configure``, ``_activate``,
``_deactivate``, ``_close``, ``_advance`` (optional, no-ops by default).
``_deactivate`` must leave the plant commanded to zero velocity.

Drivers are single-threaded objects: one loop owns one driver.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from types import TracebackType
from typing import TYPE_CHECKING, ClassVar, ParamSpec, TypeVar

from hil_bench.errors import ConfigError, LifecycleError, LimitError, StaleDataError

from .types import Command, Observation
from .uri import UriForm

if TYPE_CHECKING:
    from .context import DriverContext
    from .uri import DriverSpec

__all__ = ["Driver", "DriverState", "DriverStats"]

_D = TypeVar("_D", bound="Driver")
_P = ParamSpec("_P")
_T = TypeVar("_T")


class DriverState(Enum):
    """Where a driver is in its lifecycle."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    CLOSED = "closed"


@dataclass(frozen=True, slots=True)
class DriverStats:
    """A snapshot of a driver's counters.

    Attributes:
        reads: observations delivered.
        writes: commands passed to the transport.
        advances: ``advance()`` calls completed.
        refused: calls refused by the base's rules (wrong state, bad command,
            an observation stamp that is not a number).
        errors: exceptions raised by the subclass's hooks.
        stale: observations delivered whose ``seq`` did not increase or whose
            stamp went backwards (handed on, counted).
    """

    reads: int = 0
    writes: int = 0
    advances: int = 0
    refused: int = 0
    errors: int = 0
    stale: int = 0


_READABLE = (DriverState.INACTIVE, DriverState.ACTIVE)


class Driver(ABC):
    """Abstract driver: one plant (simulated or real) behind one transport."""

    #: Short name used in messages and logs; subclasses override.
    name: str = "driver"
    #: What follows the scheme in this driver's URIs (a registry entry may say it too).
    uri_form: ClassVar[UriForm] = UriForm.NAME

    def __init__(self) -> None:
        self._state = DriverState.UNCONFIGURED
        self._reads = 0
        self._writes = 0
        self._advances = 0
        self._refused = 0
        self._errors = 0
        self._stale = 0
        self._last_read_seq = -1
        self._last_read_stamp_s = -math.inf
        self._last_command_seq = -1

    # -- construction from a registry URI ------------------------------------------------

    @classmethod
    def from_spec(cls: type[_D], spec: DriverSpec, context: DriverContext) -> _D:
        """Build a driver from a parsed URI and the run's :class:`DriverContext`.

        The default accepts a bare name, no options, and calls ``cls()``; transports
        with a host, port, channel or options override this.

        Raises:
            ConfigError: the URI or the context's options carry what this driver does
                not understand.
        """
        if spec.host is not None or spec.port is not None or spec.path or spec.options:
            raise ConfigError(
                f"driver URI {spec.uri!r}: {cls.__name__} takes no address or options"
            )
        context.refuse_unknown_options(spec.scheme)
        return cls()

    # -- introspection ---------------------------------------------------------------------

    @property
    def state(self) -> DriverState:
        """The current lifecycle state."""
        return self._state

    @property
    def lockstep(self) -> bool:
        """True when ``advance(period_s)`` advances the plant by exactly ``period_s``."""
        return False

    @property
    def unwrapped(self) -> Driver:
        """The driver itself; a wrapper answers the innermost driver it wraps."""
        return self

    def injected_counts(self) -> dict[str, int]:
        """What fault injection added, by name; a plain driver injects nothing."""
        return {}

    @property
    def camera_mode(self) -> str | None:
        """How this driver sees, for the run log ("analytic projection", "frames over TCP",
        ...); None where the driver does not say."""
        return None

    @property
    def last_latency_s(self) -> float | None:
        """The command-to-application latency of the newest command seen applied, s;
        None where the driver does not measure it (or has not yet)."""
        return None

    @property
    def last_command_seq(self) -> int:
        """``seq`` of the last command accepted by ``write``; ``-1`` before the first."""
        return self._last_command_seq

    @property
    def stats(self) -> DriverStats:
        """A snapshot of the counters."""
        return DriverStats(
            self._reads, self._writes, self._advances, self._refused, self._errors, self._stale
        )

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} {self._state.value}>"

    # -- lifecycle ---------------------------------------------------------------------------

    def configure(self) -> None:
        """UNCONFIGURED -> INACTIVE: open the link; state becomes readable."""
        self._require("configure", (DriverState.UNCONFIGURED,))
        self._call_hook(self._configure)
        self._state = DriverState.INACTIVE

    def activate(self) -> None:
        """INACTIVE -> ACTIVE: commands are accepted from now on."""
        self._require("activate", (DriverState.INACTIVE,))
        self._call_hook(self._activate)
        self._state = DriverState.ACTIVE

    def deactivate(self) -> None:
        """ACTIVE -> INACTIVE: command zero velocity and refuse further commands.

        The state becomes INACTIVE even if the hook raises (then it re-raises):
        a driver must never stay ACTIVE after being told to stop.
        """
        self._require("deactivate", (DriverState.ACTIVE,))
        self._state = DriverState.INACTIVE
        self._call_hook(self._deactivate)

    def close(self) -> None:
        """Any state -> CLOSED; deactivates first if ACTIVE. Safe to call twice.

        The state is CLOSED afterwards even if a hook raises; the first error
        is re-raised after both hooks ran.
        """
        if self._state is DriverState.CLOSED:
            return
        first_error: BaseException | None = None
        try:
            if self._state is DriverState.ACTIVE:
                self.deactivate()
        except Exception as exc:  # re-raised below, after _close ran
            first_error = exc
        configured = self._state is not DriverState.UNCONFIGURED
        self._state = DriverState.CLOSED
        try:
            if configured:
                self._call_hook(self._close)
        except Exception as exc:
            first_error = first_error or exc
        if first_error is not None:
            raise first_error

    def __enter__(self: _D) -> _D:
        """Configure and activate as needed; returns the driver."""
        if self._state is DriverState.UNCONFIGURED:
            self.configure()
        if self._state is DriverState.INACTIVE:
            self.activate()
        self._require("enter", (DriverState.ACTIVE,))
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- per tick ------------------------------------------------------------------------------

    def read(self) -> Observation:
        """Return the newest observation (INACTIVE or ACTIVE).

        A stale observation (``seq`` not above the newest seen, or a stamp before
        it) is counted in ``stats.stale`` and returned as it is.

        Raises:
            LifecycleError: the driver is UNCONFIGURED or CLOSED.
            StaleDataError: the observation's stamp is not a number.
        """
        if self._state not in _READABLE:
            self._require("read", _READABLE)
        try:
            obs = self._read()
        except Exception:
            self._errors += 1
            raise
        if math.isnan(obs.stamp_s):
            self._refused += 1
            raise StaleDataError(f"{self.name}: observation {obs.seq} has no time stamp (NaN)")
        self._reads += 1
        if obs.seq <= self._last_read_seq or obs.stamp_s < self._last_read_stamp_s:
            self._stale += 1
            return obs
        self._last_read_seq = obs.seq
        self._last_read_stamp_s = obs.stamp_s
        return obs

    def write(self, cmd: Command) -> None:
        """Send one velocity command (ACTIVE only).

        Raises:
            LifecycleError: the driver is not ACTIVE.
            LimitError: a velocity component or the stamp is not finite, the
                velocity is not 3 long, or ``seq`` does not increase.
        """
        if self._state is not DriverState.ACTIVE:
            self._require("write", (DriverState.ACTIVE,))
        velocity = cmd.velocity_mm_s
        if len(velocity) != 3 or not all(math.isfinite(v) for v in velocity):
            self._refused += 1
            raise LimitError(f"{self.name}: command {cmd.seq}: velocity {velocity!r} mm/s")
        if not math.isfinite(cmd.stamp_s):
            self._refused += 1
            raise LimitError(f"{self.name}: command {cmd.seq}: stamp {cmd.stamp_s!r} s")
        if cmd.seq <= self._last_command_seq:
            self._refused += 1
            raise LimitError(f"{self.name}: command seq {cmd.seq} after {self._last_command_seq}")
        try:
            self._write(cmd)
        except Exception:
            self._errors += 1
            raise
        self._last_command_seq = cmd.seq
        self._writes += 1

    def advance(self, period_s: float) -> None:
        """Let one sampling period of ``period_s`` seconds pass (INACTIVE or ACTIVE).

        Lockstep drivers step the plant exactly ``period_s``; real-time drivers
        do nothing (their plant runs on its own clock).

        Raises:
            ConfigError: ``period_s`` is not finite and positive.
        """
        if self._state not in _READABLE:
            self._require("advance", _READABLE)
        if not (math.isfinite(period_s) and period_s > 0.0):
            self._refused += 1
            raise ConfigError(f"{self.name}: period_s = {period_s!r}: must be finite and > 0")
        try:  # the per-tick hooks count their errors inline (no helper call per tick)
            self._advance(period_s)
        except Exception:
            self._errors += 1
            raise
        self._advances += 1

    # -- hooks -----------------------------------------------------------------------------------

    def _configure(self) -> None:
        """Open the link (connect, load the plant). Default: nothing."""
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

    def _advance(self, period_s: float) -> None:
        """Lockstep drivers: step the plant ``period_s`` seconds. Default: nothing."""
        return None

    @abstractmethod
    def _read(self) -> Observation:
        """Return the next observation with a fresh, larger ``seq``."""

    @abstractmethod
    def _write(self, cmd: Command) -> None:
        """Hand an already validated command to the transport."""

    # -- helpers ---------------------------------------------------------------------------------

    def _require(self, operation: str, allowed: tuple[DriverState, ...]) -> None:
        if self._state not in allowed:
            self._refused += 1
            wanted = " or ".join(s.name for s in allowed)
            raise LifecycleError(
                f"{self.name}: {operation}() needs state {wanted}, driver is {self._state.name}"
            )

    def _call_hook(self, hook: Callable[_P, _T], *args: _P.args, **kwargs: _P.kwargs) -> _T:
        try:
            return hook(*args, **kwargs)
        except Exception:
            self._errors += 1
            raise
