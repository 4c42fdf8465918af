"""Drivers: one plant (simulated or real) behind one transport.

:mod:`drivers.base` holds the :class:`Driver` base and its lifecycle,
:mod:`drivers.types` the messages, :mod:`drivers.registry` the names and URIs
(``sim``, ``loopback``, ``socket://host:port``, ``can://interface/channel``),
:mod:`drivers.contract` the contract suite every driver passes. Transports
(``drivers.sim``, ``drivers.loopback``, ...) are imported only when chosen, so
importing this package imports no transport.
"""

from .base import Driver, DriverState, DriverStats
from .registry import (
    DEFAULT_REGISTRY,
    DriverEntry,
    DriverSpec,
    Registry,
    UriForm,
    create_driver,
    parse_driver_uri,
)
from .types import Command, Observation, RobotState, RobotStatus, Truth

__all__ = [
    "DEFAULT_REGISTRY",
    "Command",
    "Driver",
    "DriverEntry",
    "DriverSpec",
    "DriverState",
    "DriverStats",
    "Observation",
    "Registry",
    "RobotState",
    "RobotStatus",
    "Truth",
    "UriForm",
    "create_driver",
    "parse_driver_uri",
]
