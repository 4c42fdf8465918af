"""The CAN transport: ``hilbench.dbc``, its codec, the plant node and the controller's driver.

``can://interface/channel`` names a :class:`CanDriver` (``can://virtual/hilbench``,
``can://remote/ws://127.0.0.1:54701``, ``can://socketcan/can0``); the plant side
is :func:`drivers.can.node.serve_can` (``hil-bench plant --transport can``).
See ``docs/can.md``.
"""

from .client import CanDriver

__all__ = ["CanDriver"]
