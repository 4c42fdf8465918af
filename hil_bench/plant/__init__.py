"""The PyBullet plant: robot loading, resolved-rate motion, targets, noise.

``Plant(PlantConfig(...))`` is the entry point; see docs/plant.md.
"""

from hil_bench.plant.config import PlantConfig
from hil_bench.plant.plant import Measurement, Plant

__all__ = ["Measurement", "Plant", "PlantConfig"]
