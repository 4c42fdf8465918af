"""Named parameter presets: Table I (simulation), Tables II and III (experiment, x and y).

The shipped presets live in ``presets.toml`` beside this module. A user file of
the same shape (``[axis.NAME]`` tables of :class:`AxisParams` fields and
``[controller.NAME]`` tables whose ``x``/``y`` are an axis preset's name or an
inline table, optionally ``base = "NAME"`` plus overrides) is read by
:func:`load_presets`; its names are added to, and may shadow, the shipped ones.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil_bench.adrc.params import AxisParams, ControllerParams
from hil_bench.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SHIPPED_PRESETS = Path(__file__).with_name("presets.toml")


@dataclass(frozen=True)
class PresetLibrary:
    """Axis and controller presets by name."""

    axes: dict[str, AxisParams] = field(default_factory=dict)
    controllers: dict[str, ControllerParams] = field(default_factory=dict)
    descriptions: dict[str, str] = field(default_factory=dict)

    def controller(self, name: str) -> ControllerParams:
        """The two-axis preset ``name``; unknown names are refused, listing the known ones."""
        try:
            return self.controllers[name]
        except KeyError:
            known = ", ".join(sorted(self.controllers))
            raise ConfigError(f"unknown controller preset {name!r}; known: {known}") from None

    def axis(self, name: str) -> AxisParams:
        """The axis preset ``name``."""
        try:
            return self.axes[name]
        except KeyError:
            known = ", ".join(sorted(self.axes))
            raise ConfigError(f"unknown axis preset {name!r}; known: {known}") from None


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as handle:
            data: dict[str, Any] = tomllib.load(handle)
            return data
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read preset file: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def _axis_from(spec: Any, axes: dict[str, AxisParams], where: str) -> AxisParams:
    if isinstance(spec, str):
        if spec not in axes:
            raise ConfigError(f"{where}: unknown axis preset {spec!r}")
        return axes[spec]
    if not isinstance(spec, dict):
        raise ConfigError(f"{where}: must be an axis preset name or a table")
    values = dict(spec)
    base = values.pop("base", None)
    if base is not None:
        if base not in axes:
            raise ConfigError(f"{where}.base: unknown axis preset {base!r}")
        values = {**axes[base].to_dict(), **values}
    return AxisParams.from_mapping(values, where)


def merge_presets(data: dict[str, Any], source: str, into: PresetLibrary) -> PresetLibrary:
    """Add the presets of a parsed TOML document to ``into``; return the new library."""
    unknown = sorted(set(data) - {"axis", "controller"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level table {unknown[0]!r}")
    axes = dict(into.axes)
    for name, values in data.get("axis", {}).items():
        axes[name] = _axis_from(values, axes, f"{source}: axis.{name}")
    controllers = dict(into.controllers)
    descriptions = dict(into.descriptions)
    for name, table in data.get("controller", {}).items():
        where = f"{source}: controller.{name}"
        extra = sorted(set(table) - {"x", "y", "description"})
        if extra:
            raise ConfigError(f"{where}.{extra[0]}: unknown key")
        for axis_name in ("x", "y"):
            if axis_name not in table:
                raise ConfigError(f"{where}.{axis_name}: missing")
        controllers[name] = ControllerParams(
            x=_axis_from(table["x"], axes, f"{where}.x"),
            y=_axis_from(table["y"], axes, f"{where}.y"),
            name=name,
        )
        descriptions[name] = str(table.get("description", ""))
    return PresetLibrary(axes, controllers, descriptions)


def load_presets(path: str | Path | None = None) -> PresetLibrary:
    """The shipped presets, plus those of the file ``path`` when given."""
    library = merge_presets(_read_toml(SHIPPED_PRESETS), SHIPPED_PRESETS.name, PresetLibrary())
    if path is not None:
        file_path = Path(path)
        library = merge_presets(_read_toml(file_path), str(file_path), library)
    return library


def controller_preset(name: str, path: str | Path | None = None) -> ControllerParams:
    """Shortcut: the controller preset ``name`` (``"table1"``, ``"experiment"``, ...)."""
    return load_presets(path).controller(name)
