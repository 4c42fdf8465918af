"""One PyBullet world per test module (building one costs a few ms, stepping is cheap)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from hil_bench.plant import Plant, PlantConfig


@pytest.fixture(scope="module")
def plant() -> Iterator[Plant]:
    with Plant(PlantConfig(seed=7)) as p:
        yield p
