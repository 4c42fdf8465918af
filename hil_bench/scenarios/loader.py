"""Loading scenario files (TOML), applying ``field=value`` overrides, and validation errors.

A scenario is named by a shipped name (``paper-static``) or a path to a
``.toml`` file. Overrides are dotted field paths with TOML values, e.g.
``controller.period_s=0.01`` or ``plant.target.position_px=[150, 20]``; a bare
word that is not valid TOML is taken as a string (``run.mode=rendered``). Any
error — unreadable file, bad TOML, unknown or out-of-range field — raises
:class:`~hil_bench.errors.ScenarioError` whose message names the file and the
field.
"""

from __future__ import annotations

import copy
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from hil_bench.errors import ScenarioError
from hil_bench.scenarios.schema import PlantSpec, Scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

SHIPPED_DIR = Path(__file__).with_name("shipped")


def list_shipped() -> dict[str, str]:
    """Shipped scenario names and their one-line descriptions."""
    result = {}
    for path in sorted(SHIPPED_DIR.glob("*.toml")):
        description = str(_read(path).get("description", "")).strip()
        result[path.stem] = description.splitlines()[0] if description else ""
    return result


def resolve(name_or_path: str | Path) -> Path:
    """The file of a shipped name, or the given path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" or candidate.exists():
        return candidate
    shipped = SHIPPED_DIR / f"{name_or_path}.toml"
    if shipped.exists():
        return shipped
    known = ", ".join(sorted(list_shipped()))
    raise ScenarioError(f"no scenario {str(name_or_path)!r}: not a file, not one of: {known}")


def _read(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as handle:
            data: dict[str, Any] = tomllib.load(handle)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return data


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


_DEFAULT_CAMERA: str = PlantSpec.model_fields["camera"].default
"""The camera preset a scenario without ``plant.camera`` has (what ``--set
plant.camera.FIELD=...`` overrides there)."""


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """A copy of ``data`` with each ``dotted.path=value`` override set."""
    result = copy.deepcopy(dict(data))
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"override {item!r}: expected FIELD=VALUE")
        parts = key.strip().split(".")
        node: dict[str, Any] = result
        for depth, part in enumerate(parts[:-1]):
            is_camera = parts[: depth + 1] == ["plant", "camera"]
            child = node.setdefault(part, _DEFAULT_CAMERA if is_camera else {})
            if isinstance(child, str) and is_camera:
                child = node[part] = {"preset": child}  # a preset, overridden field by field
            if not isinstance(child, dict):
                raise ScenarioError(f"override {item!r}: {part} is not a table")
            node = child
        node[parts[-1]] = _parse_value(text.strip())
    return result


def _format_errors(source: str, error: ValidationError) -> str:
    lines = []
    for problem in error.errors():
        location = ".".join(str(part) for part in problem["loc"])
        lines.append(f"{source}: {location or '(top level)'}: {problem['msg']}")
    return "\n".join(lines)


def scenario_from_mapping(data: Mapping[str, Any], source: str = "<scenario>") -> Scenario:
    """Validate a parsed scenario; errors name ``source`` and each bad field."""
    try:
        return Scenario.model_validate(dict(data))
    except ValidationError as exc:
        raise ScenarioError(_format_errors(source, exc)) from None


def load_scenario(name_or_path: str | Path, overrides: Iterable[str] = ()) -> tuple[Scenario, Path]:
    """Load, override and validate a scenario; return it with its file's path."""
    path = resolve(name_or_path)
    data = apply_overrides(_read(path), overrides)
    return scenario_from_mapping(data, str(path)), path
