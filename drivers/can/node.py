"""The plant server on a CAN bus: what ``hil-bench plant --transport can`` runs.

:func:`serve_can` opens the bus (:func:`drivers.can.bus.open_bus`), records its
traffic (``--can-log``, BLF or ASC), runs the real-time
:class:`~hil_bench.server.servo.ServoLoop` (five STATE frames per servo cycle)
and feeds every received frame to a :class:`~drivers.can.plant_node.CanPlantNode`
(one controller at a time, lockstep STEP, heartbeat consumer timeout, ERROR
frames for bad frames; see its docstring and ``docs/can.md``) until ``stop`` is set.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from hil_bench.errors import LinkError
from hil_bench.server.core import PlantServerCore
from hil_bench.server.servo import ServoLoop

from .bus import CanLink, open_bus
from .codec import DBC_PATH, protocol_version
from .plant_node import CanPlantNode

__all__ = ["CanPlantNode", "serve_can"]


def serve_can(
    core: PlantServerCore,
    *,
    interface: str,
    channel: str,
    bitrate: int | None,
    log_path: str | None,
    announce: Callable[[str], None],
    stop: threading.Event,
) -> None:
    """Run the plant node on a CAN bus until ``stop`` is set (blocking).

    Args:
        core: the robot.
        interface, channel, bitrate: the python-can bus (see :func:`drivers.can.bus.open_bus`).
        log_path: record all bus traffic to this ``.blf`` / ``.asc`` file.
        announce: told which bus the node is on, once it listens.
        stop: set it to stop the node.
    """
    link = CanLink(open_bus(interface, channel, bitrate), log_path, name=f"{interface}/{channel}")
    node = CanPlantNode(core, link.send)
    servo = ServoLoop(core, node.publish_state)
    try:
        servo.start()
        rate = "" if bitrate is None else f", {bitrate} bit/s"
        log = f"; recording to {log_path}" if log_path else ""
        announce(
            f"hil-bench plant: CAN node on {interface} channel {channel}{rate}, "
            f"{DBC_PATH.name} v{protocol_version()}, heartbeat consumer timeout "
            f"{node.consumer_timeout_s * 1e3:.0f} ms{log}"
        )
        while not stop.is_set():
            frame = link.recv(0.005)
            if frame is not None:
                node.handle(frame)
            node.tick()
            servo.raise_if_failed()
    except LinkError as exc:  # the bus went away: stop the robot, say so in one line
        with core.lock:
            core.close()
        raise LinkError(f"{exc}; the robot was stopped and the node exits") from None
    finally:
        servo.stop()
        link.close()
