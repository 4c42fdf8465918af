"""Driver names and URIs mapped to ``"module:Class"`` strings, imported only when chosen.

URI forms (one per scheme, see ``docs/drivers.md``)::

    sim                          a bare name          -> drivers.sim:SimDriver
    loopback?seed=3&noise_px=5   a name with options  -> drivers.loopback:LoopbackDriver
    socket://127.0.0.1:5000      host and port        -> drivers.socket:SocketDriver
    can://virtual/vcan0          interface / channel  -> drivers.can:CanDriver
    can://remote/ws://127.0.0.1:54701?bitrate=500000

Options follow ``?`` as ``key=value`` pairs joined by ``&``; they reach the
driver's :meth:`Driver.from_spec` as strings. There is no process-wide mutable
state: a :class:`Registry` is an immutable value, :data:`DEFAULT_REGISTRY`
holds the shipped schemes, and :meth:`Registry.with_entry` returns a new one.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType
from typing import Any

from hil_bench.errors import ConfigError

from .base import Driver

__all__ = [
    "DEFAULT_REGISTRY",
    "DriverEntry",
    "DriverSpec",
    "Registry",
    "UriForm",
    "create_driver",
    "parse_driver_uri",
]


class UriForm(Enum):
    """What follows a scheme in a driver URI."""

    NAME = "name"  # nothing: "sim", "loopback" (options allowed)
    HOST_PORT = "host:port"  # "socket://host:port"
    INTERFACE_CHANNEL = "interface/channel"  # "can://interface/channel"


@dataclass(frozen=True, slots=True)
class DriverEntry:
    """One scheme: where its class lives and what its URIs look like."""

    scheme: str
    target: str  # "package.module:ClassName"
    form: UriForm = UriForm.NAME


@dataclass(frozen=True, slots=True)
class DriverSpec:
    """A parsed driver URI.

    Attributes:
        uri: the URI as given.
        scheme: ``"sim"``, ``"socket"``, ``"can"``, ...
        host: socket host or CAN interface; ``None`` for a bare name.
        port: TCP port, 1..65535; ``None`` unless ``host:port``.
        path: CAN channel (may itself contain ``/`` and ``:``); ``""`` if none.
        options: ``?key=value&...`` pairs, values as strings.
    """

    uri: str
    scheme: str
    host: str | None = None
    port: int | None = None
    path: str = ""
    options: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))


_DEFAULT_ENTRIES = (
    DriverEntry("sim", "drivers.sim:SimDriver"),
    DriverEntry("loopback", "drivers.loopback:LoopbackDriver"),
    DriverEntry("socket", "drivers.socket:SocketDriver", UriForm.HOST_PORT),
    DriverEntry("can", "drivers.can:CanDriver", UriForm.INTERFACE_CHANNEL),
)


class Registry:
    """An immutable map from scheme to :class:`DriverEntry`."""

    def __init__(self, entries: Mapping[str, DriverEntry] | None = None) -> None:
        table = dict(entries) if entries is not None else {e.scheme: e for e in _DEFAULT_ENTRIES}
        for scheme, entry in table.items():
            if scheme != entry.scheme or not scheme.isidentifier() or ":" not in entry.target:
                raise ConfigError(f"driver registry entry {scheme!r} -> {entry!r} is malformed")
        self._entries: Mapping[str, DriverEntry] = MappingProxyType(table)

    def with_entry(self, entry: DriverEntry) -> Registry:
        """A new registry with ``entry`` added (or replacing its scheme)."""
        return Registry({**self._entries, entry.scheme: entry})

    @property
    def schemes(self) -> tuple[str, ...]:
        """The registered schemes, sorted."""
        return tuple(sorted(self._entries))

    def __iter__(self) -> Iterator[DriverEntry]:
        return iter(self._entries[s] for s in self.schemes)

    def entry(self, scheme: str) -> DriverEntry:
        """The entry of ``scheme``; :class:`ConfigError` if unknown."""
        try:
            return self._entries[scheme]
        except KeyError:
            known = ", ".join(self.schemes)
            raise ConfigError(f"unknown driver scheme {scheme!r} (known: {known})") from None

    def parse(self, uri: str) -> DriverSpec:
        """Parse ``uri`` by its scheme's form; :class:`ConfigError` naming it if bad."""
        text = uri.strip()
        scheme, sep, rest = text.partition("://")
        if not sep:
            scheme, _, query = text.partition("?")
            rest = "?" + query if query else ""
        try:
            entry = self.entry(scheme)
        except ConfigError as exc:
            raise ConfigError(f"driver URI {uri!r}: {exc}") from None
        rest, _, query = rest.partition("?")
        options = _parse_options(uri, query)
        if entry.form is UriForm.NAME:
            if rest:
                raise ConfigError(f"driver URI {uri!r}: {scheme!r} takes no address")
            return DriverSpec(uri, scheme, options=options)
        if entry.form is UriForm.HOST_PORT:
            host, port = _parse_host_port(uri, rest)
            return DriverSpec(uri, scheme, host=host, port=port, options=options)
        interface, slash, channel = rest.partition("/")
        if not interface or not slash or not channel:
            raise ConfigError(f"driver URI {uri!r}: expected {scheme}://interface/channel")
        return DriverSpec(uri, scheme, host=interface, path=channel, options=options)

    def load(self, scheme: str) -> type[Driver]:
        """Import the class of ``scheme`` (only now); :class:`ConfigError` if it fails."""
        target = self.entry(scheme).target
        module_name, _, class_name = target.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ConfigError(f"driver {scheme!r}: cannot import {module_name}: {exc}") from exc
        cls = getattr(module, class_name, None)
        if not (isinstance(cls, type) and issubclass(cls, Driver)):
            raise ConfigError(f"driver {scheme!r}: {target} is not a Driver subclass")
        return cls

    def create(self, uri: str, **kwargs: Any) -> Driver:
        """Parse ``uri``, import its class and build an UNCONFIGURED driver."""
        spec = self.parse(uri)
        cls = self.load(spec.scheme)
        try:
            return cls.from_spec(spec, **kwargs)
        except ConfigError as exc:
            if uri in str(exc):
                raise
            raise ConfigError(f"driver URI {uri!r}: {exc}") from exc


def _parse_options(uri: str, query: str) -> Mapping[str, str]:
    options: dict[str, str] = {}
    for pair in filter(None, query.split("&")):
        key, eq, value = pair.partition("=")
        if not key or not eq or key in options:
            raise ConfigError(f"driver URI {uri!r}: bad or repeated option {pair!r}")
        options[key] = value
    return MappingProxyType(options)


def _parse_host_port(uri: str, rest: str) -> tuple[str, int]:
    if rest.startswith("["):  # [::1]:5000
        host, bracket, port_text = rest[1:].partition("]")
        port_text = port_text[1:] if bracket and port_text.startswith(":") else ""
    else:
        host, _, port_text = rest.rpartition(":")
    if not host or "/" in host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ConfigError(f"driver URI {uri!r}: expected host:port with port 1..65535")
    return host, int(port_text)


DEFAULT_REGISTRY = Registry()
"""The shipped schemes: ``sim``, ``loopback``, ``socket``, ``can``."""


def parse_driver_uri(uri: str, *, registry: Registry = DEFAULT_REGISTRY) -> DriverSpec:
    """Parse a driver name or URI; see the module docstring for the forms."""
    return registry.parse(uri)


def create_driver(uri: str, *, registry: Registry = DEFAULT_REGISTRY, **kwargs: Any) -> Driver:
    """Build the UNCONFIGURED driver a name or URI names; ``kwargs`` go to its class."""
    return registry.create(uri, **kwargs)
