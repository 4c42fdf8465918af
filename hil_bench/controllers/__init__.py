"""The controller's room: what turns image-space controls into robot commands.

* :mod:`.pairing` -- which signed robot axis each image axis's control drives.
"""

from hil_bench.controllers.pairing import AxisPairing, default_pairing

__all__ = ["AxisPairing", "default_pairing"]
