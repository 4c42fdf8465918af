"""Driver URIs: their forms and their parsed value (no driver is imported here).

URI forms (one per scheme, see ``docs/drivers.md``)::

    sim                          a bare name          (UriForm.NAME)
    loopback?seed=3&noise_px=5   a name with options  (UriForm.NAME)
    socket://127.0.0.1:5000      host and port        (UriForm.HOST_PORT)
    can://virtual/vcan0          interface / channel  (UriForm.INTERFACE_CHANNEL)
    can://remote/ws://127.0.0.1:54701?bitrate=500000

Options follow ``?`` as ``key=value`` pairs joined by ``&``; they reach the
driver's ``from_spec`` as strings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from hil_bench.errors import ConfigError

__all__ = ["DriverSpec", "UriForm", "parse_uri"]


class UriForm(Enum):
    """What follows a scheme in a driver URI."""

    NAME = "name"  # nothing: "sim", "loopback" (options allowed)
    HOST_PORT = "host:port"  # "socket://host:port"
    INTERFACE_CHANNEL = "interface/channel"  # "can://interface/channel"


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


def split_scheme(uri: str) -> tuple[str, str]:
    """``(scheme, rest)`` of a URI; ``rest`` keeps its ``?query``."""
    text = uri.strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, _, query = text.partition("?")
        rest = "?" + query if query else ""
    return scheme, rest


def parse_uri(uri: str, form: UriForm) -> DriverSpec:
    """Parse ``uri`` by ``form``; :class:`ConfigError` naming it if it does not fit."""
    scheme, rest = split_scheme(uri)
    rest, _, query = rest.partition("?")
    options = _parse_options(uri, query)
    if form is UriForm.NAME:
        if rest:
            raise ConfigError(f"driver URI {uri!r}: {scheme!r} takes no address")
        return DriverSpec(uri, scheme, options=options)
    if form is UriForm.HOST_PORT:
        host, port = _parse_host_port(uri, rest)
        return DriverSpec(uri, scheme, host=host, port=port, options=options)
    interface, slash, channel = rest.partition("/")
    if not interface or not slash or not channel:
        raise ConfigError(f"driver URI {uri!r}: expected {scheme}://interface/channel")
    return DriverSpec(uri, scheme, host=interface, path=channel, options=options)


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
