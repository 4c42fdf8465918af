"""The PyBullet plant: robot loading, resolved-rate motion, targets, noise, truth.

``Plant(PlantConfig(...))`` is the entry point; see docs/plant.md.
"""

from hil_bench.plant.config import PlantConfig
from hil_bench.plant.pairing import AxisPairing, default_pairing
from hil_bench.plant.plant import Observation, Plant

__all__ = ["AxisPairing", "Observation", "Plant", "PlantConfig", "default_pairing"]
