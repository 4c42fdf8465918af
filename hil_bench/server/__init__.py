"""The plant service: the robot-controller behaviour every plant path goes through.

:class:`~hil_bench.server.session.ServoSession` holds one controller's session
with the plant (enable/disable, velocity and ALTER set-points, the watchdog, the
velocity and acceleration limits, and the one state record,
:class:`~hil_bench.server.sample.PlantSample`), and
:class:`~hil_bench.server.core.PlantServerCore` makes sure only one controller
holds the robot at a time. The in-process ``sim`` driver calls them directly; the
socket server and the CAN node decode messages, call them, and encode the replies.
"""

from hil_bench.server.core import PlantServerCore, ServiceConfig, SessionOptions
from hil_bench.server.sample import PlantSample
from hil_bench.server.session import ServoSession

__all__ = ["PlantSample", "PlantServerCore", "ServiceConfig", "ServoSession", "SessionOptions"]
