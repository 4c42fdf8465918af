"""The CAN side's link errors: a bus that cannot open, a silent node, a dead receiver.

As python-can separates CanInterfaceNotImplementedError (configuration) from
CanInitializationError and CanTimeoutError (the bus): a wrong interface is a
ConfigError, a bus that cannot be opened or whose receiver died a LinkError, a
node that does not answer within ``timeout_s`` a LinkTimeoutError.
"""

from __future__ import annotations

import socket
from typing import Any

import can
import pytest

from drivers.can import CanDriver
from drivers.can.bus import CanLink, open_bus
from drivers.lifecycle import DriverState
from hil_bench.errors import ConfigError, LinkError, LinkTimeoutError

from .conftest import fresh_channel


class _DeadBus(can.BusABC):
    """A bus whose every receive fails, as a bus whose adapter was unplugged."""

    def __init__(self) -> None:
        super().__init__(channel="dead")
        self.channel_info = "dead bus"

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        return None

    def _recv_internal(self, timeout: float | None) -> tuple[None, bool]:
        raise can.CanOperationError("the adapter is gone")


def test_an_unknown_interface_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="CAN bus no-such-interface/x: cannot open"):
        open_bus("no-such-interface", "x")


def test_a_remote_bus_nobody_serves_is_a_link_error_naming_it() -> None:
    with socket.create_server(("127.0.0.1", 0)) as probe:
        port = probe.getsockname()[1]
    url = f"ws://127.0.0.1:{port}"
    with pytest.raises(LinkError, match=f"CAN bus remote/{url}: cannot open"):
        open_bus("remote", url)


def test_a_node_that_never_answers_is_a_link_timeout() -> None:
    channel = fresh_channel("silent")
    driver = CanDriver("virtual", channel, client_id=4, timeout_s=0.05)
    with pytest.raises(LinkTimeoutError, match=f"no HELLO_ACK within 0.05 s on virtual/{channel}"):
        driver.configure()
    assert driver.state is DriverState.ERROR
    driver.close()  # nothing left open: the failed configure released the bus
    assert driver.state is DriverState.CLOSED


def test_a_receiver_that_died_is_a_link_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def dead_bus(*_: Any) -> can.BusABC:
        return _DeadBus()

    monkeypatch.setattr("drivers.can.client.open_bus", dead_bus)
    driver = CanDriver("virtual", "unplugged", client_id=4, timeout_s=2.0)
    with pytest.raises(LinkError, match="the CAN bus virtual/unplugged went away: the adapter"):
        driver.configure()
    driver.close()


def test_a_send_the_bus_refuses_is_a_link_error() -> None:
    class _FullBus(_DeadBus):
        def send(self, msg: can.Message, timeout: float | None = None) -> None:
            raise can.CanOperationError("transmit buffer full")

    link = CanLink(_FullBus(), name="socketcan/can9")
    with pytest.raises(LinkError, match="CAN bus socketcan/can9: send failed: transmit buffer"):
        link.send(can.Message(arbitration_id=1, data=b""))
    link.close()
