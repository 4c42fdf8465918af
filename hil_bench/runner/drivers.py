"""The run's driver: its typed context from the scenario, and the driver built from it."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from drivers.base import Driver
from drivers.context import DriverContext
from drivers.registry import Registry, default_registry
from hil_bench.runner.faults import wrap_faults
from hil_bench.scenarios.plant import plant_config_from_scenario, service_config_from_scenario
from hil_bench.scenarios.schema import Scenario

__all__ = ["build_driver", "driver_context"]


def driver_context(
    scenario: Scenario,
    base_dir: Path | None = None,
    options: Mapping[str, object] | None = None,
) -> DriverContext:
    """The slice of ``scenario`` a driver is built from (no driver reads the scenario)."""
    return DriverContext(
        time_mode=scenario.run.time_mode,
        period_s=scenario.controller.period_s,
        seed=scenario.run.seed,
        hand_start_px=scenario.plant.hand_start_px,
        plant=plant_config_from_scenario(scenario, base_dir),
        service=service_config_from_scenario(scenario),
        base_dir=base_dir,
        options=MappingProxyType(dict(options or {})),
    )


def build_driver(
    scenario: Scenario,
    base_dir: Path | None = None,
    options: Mapping[str, object] | None = None,
    *,
    registry: Registry | None = None,
) -> Driver:
    """The scenario's driver (UNCONFIGURED) from ``registry`` (default: the shipped
    drivers and the installed plug-ins), wrapped in the fault injectors of its
    ``[faults]`` table.

    Args:
        scenario: its ``run.driver`` names the driver.
        base_dir: folder relative paths in the scenario are relative to.
        options: the caller's options for the driver (``{"gui": True}``).
        registry: where the driver's scheme is looked up.
    """
    registry = registry if registry is not None else default_registry()
    context = driver_context(scenario, base_dir, options)
    driver = registry.create(scenario.run.driver, context)
    return wrap_faults(
        driver,
        scenario.faults,
        period_s=scenario.controller.period_s,
        seed=scenario.run.seed + 7919,
        start_s=scenario.approach_start_s,
    )
