"""Scenarios: the schema (:mod:`.schema`), loading with overrides (:mod:`.loader`),
and the shipped files in ``shipped/`` (``paper-static``, ``paper-circle``,
``paper-experiment``)."""

from hil_bench.scenarios.loader import (
    apply_overrides,
    list_shipped,
    load_scenario,
    scenario_from_mapping,
)
from hil_bench.scenarios.schema import Scenario

__all__ = ["Scenario", "apply_overrides", "list_shipped", "load_scenario", "scenario_from_mapping"]
