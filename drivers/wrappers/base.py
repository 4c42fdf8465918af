"""The wrapper base: a driver around a driver, after Gymnasium's ``Wrapper``.

A :class:`DriverWrapper` stores the driver it wraps as ``inner`` and is itself a
:class:`~drivers.base.Driver`: its own base checks the lifecycle and every
message, so wrappers stack (``Freeze(CameraDelay(LoopbackDriver(), ...), ...)``)
and each layer refuses a command whose ``seq`` does not increase, as the robot
does. Every hook forwards to ``inner`` by default (``_read`` returns
``inner.read()``, ``_advance`` calls ``inner.advance``, ...), so a wrapper
overrides only the hooks of the channel it acts on.

``lockstep`` is the inner driver's; :attr:`DriverWrapper.unwrapped` is the
innermost driver; a public attribute the wrapper does not define is read from
``inner``, through any depth (``driver.camera_mode``, ``driver.last_latency_s``,
``driver.plant_time_s``). Names starting with ``_`` are not forwarded.

Each wrapper counts what it injects in ``injected`` (name -> count, counted when
it acts); :meth:`DriverWrapper.injected_counts` sums the counts of the whole stack.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from ..base import Driver
from ..types import Command, Observation

__all__ = ["DriverWrapper"]


class DriverWrapper(Driver):
    """A driver that wraps ``inner`` and forwards everything it does not change.

    Args:
        inner: the wrapped driver, UNCONFIGURED; the wrapper owns it (configures,
            activates, deactivates and closes it with itself).
    """

    #: the names this wrapper counts in ``injected`` (each starts at 0)
    injects: ClassVar[tuple[str, ...]] = ()

    def __init__(self, inner: Driver) -> None:
        super().__init__()
        self.inner = inner
        self.name = f"{type(self).__name__}({inner.name})"
        #: what this wrapper injected, by name (see :meth:`injected_counts`)
        self.injected: dict[str, int] = dict.fromkeys(self.injects, 0)

    @property
    def lockstep(self) -> bool:
        """As the inner driver."""
        return self.inner.lockstep

    @property
    def camera_mode(self) -> str | None:
        """As the inner driver."""
        return self.inner.camera_mode

    @property
    def last_latency_s(self) -> float | None:
        """As the inner driver."""
        return self.inner.last_latency_s

    @property
    def unwrapped(self) -> Driver:
        """The innermost driver, below every wrapper."""
        return self.inner.unwrapped

    def injected_counts(self) -> dict[str, int]:
        """The counts of every wrapper in the stack, summed by name."""
        counts = self.inner.injected_counts()
        for key, count in self.injected.items():
            counts[key] = counts.get(key, 0) + count
        return counts

    def close(self) -> None:
        """Close this wrapper, then the inner driver whatever state this one was in."""
        try:
            super().close()
        finally:
            self.inner.close()

    if not TYPE_CHECKING:  # at run time only: mypy still checks a wrapper's own names

        def __getattr__(self, name: str) -> Any:
            """Read a public attribute this wrapper does not have from the inner driver."""
            if name.startswith("_") or name == "inner":
                raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
            wrapped = self.inner  # the next driver down: a wrapper or the real driver
            return getattr(wrapped, name)

    # -- hooks: forward to the inner driver ---------------------------------------------

    def _configure(self) -> None:
        self.inner.configure()

    def _activate(self) -> None:
        self.inner.activate()

    def _deactivate(self) -> None:
        self.inner.deactivate()

    def _close(self) -> None:
        self.inner.close()

    def _read(self) -> Observation:
        return self.inner.read()

    def _write(self, cmd: Command) -> None:
        self.inner.write(cmd)

    def _advance(self, period_s: float) -> None:
        self.inner.advance(period_s)
