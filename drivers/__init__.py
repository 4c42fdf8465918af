"""Drivers: one plant (simulated or real) behind one transport.

:mod:`drivers.base` holds the :class:`Driver` base and its per-tick rules,
:mod:`drivers.lifecycle` its states and transitions (:class:`DriverState`),
:mod:`drivers.types` the messages, :mod:`drivers.context` what a driver is built
from, :mod:`drivers.registry` the schemes (``sim``, ``loopback``,
``socket://host:port``, ``can://interface/channel``, and plug-ins),
:mod:`drivers.contract` the contract suite every driver passes. Transports
(``drivers.sim``, ``drivers.loopback``, ...) are imported only when chosen, so
importing this package imports no transport.
"""

from .base import Driver, DriverStats
from .context import DriverContext
from .lifecycle import DriverState
from .registry import DriverEntry, Registry, default_registry
from .types import Command, Observation, RobotState, Truth
from .uri import DriverSpec, UriForm

__all__ = [
    "Command",
    "Driver",
    "DriverContext",
    "DriverEntry",
    "DriverSpec",
    "DriverState",
    "DriverStats",
    "Observation",
    "Registry",
    "RobotState",
    "Truth",
    "UriForm",
    "default_registry",
]
