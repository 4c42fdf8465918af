"""The paper's ADRC as a pure, discrete library (explicit sampling period ``h``, no clock).

Parts, one module each: :mod:`~hil_bench.adrc.fal` (eq. 4),
:mod:`~hil_bench.adrc.td` (eqs. 3, 27), :mod:`~hil_bench.adrc.eso` (eqs. 8, 28),
:mod:`~hil_bench.adrc.nlsef` (eqs. 16, 30), :mod:`~hil_bench.adrc.axis`
(27-30 composed), :mod:`~hil_bench.adrc.image_controller` (eq. 25),
:mod:`~hil_bench.adrc.params` and :mod:`~hil_bench.adrc.presets` (Tables I-III),
:mod:`~hil_bench.adrc.stability` (choosing ``h``).
"""

from hil_bench.adrc.axis import AxisADRC
from hil_bench.adrc.eso import ExtendedStateObserver, SecondOrderESO
from hil_bench.adrc.fal import Fal, fal
from hil_bench.adrc.image_controller import ImageSpaceADRC
from hil_bench.adrc.nlsef import NLSEF, disturbance_rejection, saturate
from hil_bench.adrc.params import AxisParams, ControllerParams
from hil_bench.adrc.presets import PresetLibrary, controller_preset, load_presets
from hil_bench.adrc.td import FirstOrderTD, SecondOrderTD

__all__ = [
    "NLSEF",
    "AxisADRC",
    "AxisParams",
    "ControllerParams",
    "ExtendedStateObserver",
    "Fal",
    "FirstOrderTD",
    "ImageSpaceADRC",
    "PresetLibrary",
    "SecondOrderESO",
    "SecondOrderTD",
    "controller_preset",
    "disturbance_rejection",
    "fal",
    "load_presets",
    "saturate",
]
