"""The driver base class: it owns the rules, a transport writes the hooks.

:class:`Driver` is a :class:`~drivers.lifecycle.DriverLifecycle` (the states
UNCONFIGURED, INACTIVE, ACTIVE, ERROR, CLOSED and the transitions between them,
after ros2_control's hardware components and their ``on_error``; see
:mod:`drivers.lifecycle`) with the per-tick rules:

* ``read()`` and ``advance(period_s)`` are allowed in INACTIVE and ACTIVE (the
  link is up); ``write()`` only in ACTIVE; in ERROR every call but
  ``deactivate``/``close`` raises :class:`LifecycleError` naming the state and its
  cause (:attr:`Driver.error`). A *lockstep* driver's ``advance`` steps its plant
  exactly ``period_s``; a real-time driver leaves ``_advance`` a no-op.
* Any exception out of a hook enters ERROR, except a :class:`LimitError` out of
  ``_write``: the plant refused that command's value, nothing was applied, the
  link is fine, so the driver stays ACTIVE (as ``FaultyDriver`` needs).
* The base checks every transition and message and counts them in
  :class:`DriverStats`; its own refusals change no state: a command whose
  velocity is not finite or not three long, or whose ``seq`` does not increase,
  is a :class:`LimitError`; an observation whose ``seq`` does not increase or
  whose stamp goes back is *stale*, counted and handed on (the controller holds);
  one whose stamp is NaN is a :class:`StaleDataError`.

A subclass writes the hooks ``_read`` and ``_write`` (required) and
``_configure``, ``_activate``, ``_deactivate``, ``_close``, ``_advance``
(optional, no-ops by default). ``_deactivate`` must leave the plant commanded to
zero velocity; ``_configure`` must release what it opened if it raises
(``_close`` follows only a configure that succeeded). See ``docs/drivers.md``.
Drivers are single-threaded objects: one loop owns one driver.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, TypeVar

from hil_bench.errors import ConfigError, LimitError, StaleDataError

from .lifecycle import DriverLifecycle, DriverState
from .types import Command, Observation
from .uri import UriForm

if TYPE_CHECKING:
    from .context import DriverContext
    from .uri import DriverSpec

__all__ = ["Driver", "DriverStats"]

_D = TypeVar("_D", bound="Driver")


@dataclass(frozen=True, slots=True)
class DriverStats:
    """A snapshot of a driver's counters.

    Attributes:
        reads: observations delivered.
        writes: commands passed to the transport.
        advances: ``advance()`` calls completed.
        refused: calls refused by the base's rules (wrong state, bad command,
            an observation stamp that is not a number).
        errors: exceptions raised by the subclass's hooks (those that put the driver
            in ERROR and the plant's LimitError refusals of ``write``).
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


class Driver(DriverLifecycle, ABC):
    """Abstract driver: one plant (simulated or real) behind one transport."""

    #: Short name used in messages and logs; subclasses override.
    name: str = "driver"
    #: What follows the scheme in this driver's URIs (a registry entry may say it too).
    uri_form: ClassVar[UriForm] = UriForm.NAME

    def __init__(self) -> None:
        super().__init__()
        self._reads = 0
        self._writes = 0
        self._advances = 0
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

    # -- per tick ------------------------------------------------------------------------------

    def read(self) -> Observation:
        """Return the newest observation (INACTIVE or ACTIVE).

        A stale observation (``seq`` not above the newest seen, or a stamp before
        it) is counted in ``stats.stale`` and returned as it is.

        Raises:
            LifecycleError: the driver is UNCONFIGURED, ERROR or CLOSED.
            StaleDataError: the observation's stamp is not a number.
            Exception: whatever ``_read`` raised (the driver is then in ERROR).
        """
        if self._state not in _READABLE:
            self._require("read", _READABLE)
        try:
            obs = self._read()
        except BaseException as exc:
            self._fail(exc)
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
            LimitError: a velocity component or the stamp is not finite, the velocity
                is not 3 long, ``seq`` does not increase, or the plant refused it
                (from ``_write``): nothing applied, the driver stays ACTIVE.
            Exception: anything else ``_write`` raised (the driver is then in ERROR).
        """
        if self._state is not DriverState.ACTIVE:
            self._require("write", (DriverState.ACTIVE,))
        velocity = cmd.velocity_mm_s
        isfinite = math.isfinite
        if len(velocity) != 3 or not (
            isfinite(velocity[0]) and isfinite(velocity[1]) and isfinite(velocity[2])
        ):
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
        except LimitError:  # the plant refused this command's value: the link is fine
            self._errors += 1
            raise
        except BaseException as exc:
            self._fail(exc)
            raise
        self._last_command_seq = cmd.seq
        self._writes += 1

    def advance(self, period_s: float) -> None:
        """Let one sampling period of ``period_s`` seconds pass (INACTIVE or ACTIVE).

        Lockstep drivers step the plant exactly ``period_s``; real-time drivers
        do nothing (their plant runs on its own clock).

        Raises:
            LifecycleError: the driver is not INACTIVE or ACTIVE.
            ConfigError: ``period_s`` is not finite and positive.
            Exception: whatever ``_advance`` raised (the driver is then in ERROR).
        """
        if self._state not in _READABLE:
            self._require("advance", _READABLE)
        if not (math.isfinite(period_s) and period_s > 0.0):
            self._refused += 1
            raise ConfigError(f"{self.name}: period_s = {period_s!r}: must be finite and > 0")
        try:  # the per-tick hooks catch their errors inline (no helper call per tick)
            self._advance(period_s)
        except BaseException as exc:
            self._fail(exc)
            raise
        self._advances += 1

    # -- hooks -----------------------------------------------------------------------------------

    def _advance(self, period_s: float) -> None:
        """Lockstep drivers: step the plant ``period_s`` seconds. Default: nothing."""
        return None

    @abstractmethod
    def _read(self) -> Observation:
        """Return the next observation with a fresh, larger ``seq``."""

    @abstractmethod
    def _write(self, cmd: Command) -> None:
        """Hand an already validated command to the transport."""
