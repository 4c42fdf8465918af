"""The socket transport: the ``hilbench/1`` line protocol over TCP.

:mod:`drivers.socket.protocol` is the codec (pure functions, bytes <-> messages),
:mod:`drivers.socket.server` the plant server behind ``hil-bench plant
--transport socket``, :mod:`drivers.socket.client` the controller's
:class:`SocketDriver` (``socket://HOST:PORT``). See ``docs/protocol.md``.
"""

from .client import SocketDriver

__all__ = ["SocketDriver"]
