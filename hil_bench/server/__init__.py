"""The plant as a robot controller: what a plant server runs behind any transport.

:class:`~hil_bench.server.session.ServoSession` holds one controller's session
with the plant (enable/disable, velocity and ALTER set-points, the watchdog, the
velocity and acceleration limits, state reports and camera features), and
:class:`~hil_bench.server.core.PlantServerCore` makes sure only one controller
holds the robot at a time. Transports (the socket server, the CAN node) only
decode messages, call these, and encode the replies.
"""

from hil_bench.server.core import PlantServerCore, SessionOptions
from hil_bench.server.session import ServerState, ServoSession

__all__ = ["PlantServerCore", "ServerState", "ServoSession", "SessionOptions"]
