"""Driver schemes mapped to ``"module:Class"`` strings, imported only when chosen.

A :class:`Registry` is an immutable value (no process-wide mutable state):
:meth:`Registry.with_entry` returns a new one. :func:`default_registry` holds the
shipped schemes (``sim``, ``loopback``, ``socket``, ``can``) plus whatever installed
packages add through the ``hil_bench.drivers`` entry-point group, as python-can's
``can.interface`` group adds buses: a vendor package declares, in its own
``pyproject.toml``::

    [project.entry-points."hil_bench.drivers"]
    mycell = "mycell_driver:MyCellDriver"

and ``--driver mycell://...`` works with no change here. The class says its URI
form in ``uri_form`` (:class:`~drivers.uri.UriForm`). A plug-in cannot replace a
shipped scheme. The URI forms are in :mod:`drivers.uri`.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from types import MappingProxyType

from hil_bench.errors import ConfigError

from .base import Driver
from .context import DriverContext
from .uri import DriverSpec, UriForm, parse_uri, split_scheme

__all__ = [
    "ENTRY_POINT_GROUP",
    "DriverEntry",
    "Registry",
    "default_registry",
    "shipped_registry",
]

ENTRY_POINT_GROUP = "hil_bench.drivers"
"""The entry-point group third-party packages add drivers to."""


@dataclass(frozen=True, slots=True)
class DriverEntry:
    """One scheme: where its class lives and, if known without importing it, its URI form.

    ``form`` None means "the class's ``uri_form``" (read when the scheme is chosen).
    """

    scheme: str
    target: str  # "package.module:ClassName"
    form: UriForm | None = None


_SHIPPED = (
    DriverEntry("sim", "drivers.sim:SimDriver", UriForm.NAME),
    DriverEntry("loopback", "drivers.loopback:LoopbackDriver", UriForm.NAME),
    DriverEntry("socket", "drivers.socket:SocketDriver", UriForm.HOST_PORT),
    DriverEntry("can", "drivers.can:CanDriver", UriForm.INTERFACE_CHANNEL),
)


class Registry:
    """An immutable map from scheme to :class:`DriverEntry`."""

    def __init__(self, entries: Iterable[DriverEntry] = ()) -> None:
        table: dict[str, DriverEntry] = {}
        for entry in entries:
            if not entry.scheme.isidentifier() or ":" not in entry.target:
                raise ConfigError(f"driver registry entry {entry!r} is malformed")
            table[entry.scheme] = entry
        self._entries: Mapping[str, DriverEntry] = MappingProxyType(table)

    def with_entry(self, entry: DriverEntry) -> Registry:
        """A new registry with ``entry`` added (or replacing its scheme)."""
        return Registry([*self, entry])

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
        scheme, _ = split_scheme(uri)
        try:
            entry = self.entry(scheme)
        except ConfigError as exc:
            raise ConfigError(f"driver URI {uri!r}: {exc}") from None
        form = entry.form if entry.form is not None else self.load(scheme).uri_form
        return parse_uri(uri, form)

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

    def create(self, uri: str, context: DriverContext | None = None) -> Driver:
        """Parse ``uri``, import its class and build an UNCONFIGURED driver for ``context``."""
        spec = self.parse(uri)
        cls = self.load(spec.scheme)
        try:
            return cls.from_spec(spec, context if context is not None else DriverContext())
        except ConfigError as exc:
            if uri in str(exc):
                raise
            raise ConfigError(f"driver URI {uri!r}: {exc}") from exc


def shipped_registry() -> Registry:
    """The shipped schemes only: ``sim``, ``loopback``, ``socket``, ``can``."""
    return Registry(_SHIPPED)


def plugin_entries(group: str = ENTRY_POINT_GROUP) -> list[DriverEntry]:
    """The drivers installed packages declare in the entry-point ``group``."""
    return [DriverEntry(ep.name, ep.value) for ep in entry_points(group=group)]


@functools.cache
def default_registry() -> Registry:
    """The shipped schemes plus the installed plug-ins (read once; plug-ins never
    replace a shipped scheme)."""
    shipped = {entry.scheme for entry in _SHIPPED}
    plugins = [entry for entry in plugin_entries() if entry.scheme not in shipped]
    return Registry([*plugins, *_SHIPPED])
