"""The project's one error tree.

Every error raised on purpose by hil-bench derives from :class:`HilBenchError`;
each leaf also inherits the builtin it is a kind of, so callers that only know
Python's builtins still catch it::

    HilBenchError
    ├── ConfigError (ValueError)          a configuration value is wrong
    │   ├── ParameterError                a controller parameter is out of range
    │   └── ScenarioError                 a scenario file is wrong (names file and field)
    ├── LifecycleError (RuntimeError)     an operation in the wrong driver state
    ├── BusyError (RuntimeError)          the robot is held by another controller
    ├── ProtocolError (ValueError)        a malformed message, frame or header
    ├── LinkError (ConnectionError)       the link to the plant or camera is down:
    │   │                                 refused, unreachable, closed, broken, bus failed
    │   └── LinkTimeoutError (TimeoutError) the link is up but the peer did not answer in time
    ├── StaleDataError (RuntimeError)     an observation without a usable time stamp
    ├── FeatureNotFoundError (LookupError) a marker is not visible in the image
    ├── LimitError (ValueError)           a command that is not finite or not allowed
    └── DeadlineError (TimeoutError)      the loop's deadline or a watchdog expired

Which to raise on a link (after libfranka's NetworkException / ProtocolException and
python-can's CanInitializationError / CanTimeoutError): bytes that arrived but do not
decode are a :class:`ProtocolError`; a link that cannot be opened or went down is a
:class:`LinkError`; a link that is up but silent past its timeout (no reply, no state,
no frame) is a :class:`LinkTimeoutError`. Both link errors are ``OSError`` subclasses
(``ConnectionError``, ``TimeoutError``), so ``except OSError`` also catches them.

:class:`DeadlineError` is kept for the control loop's own deadline and for watchdogs;
hil-bench raises none today: the loop counts overruns instead of raising, and the plant
server's watchdog stops the robot and reports it in the state. The link timeouts that
raised it before (the socket link's reply and state waits, the CAN driver's waits) are
:class:`LinkTimeoutError`.
"""

from __future__ import annotations


class HilBenchError(Exception):
    """Base of every error hil-bench raises on purpose."""


class ConfigError(HilBenchError, ValueError):
    """A configuration value is wrong."""


class ParameterError(ConfigError):
    """A controller parameter is outside its allowed range.

    The message starts with the parameter's name, e.g. ``"eso_alpha1 = 1.5: ..."``.
    """

    def __init__(self, name: str, value: object, requirement: str) -> None:
        self.name = name
        self.value = value
        self.requirement = requirement
        super().__init__(f"{name} = {value!r}: {requirement}")


class ScenarioError(ConfigError):
    """A scenario file or scenario field is wrong; the message names where."""


class LifecycleError(HilBenchError, RuntimeError):
    """An operation was asked of a driver in a state that does not allow it."""


class BusyError(HilBenchError, RuntimeError):
    """The robot is held by another controller; only one may command it at a time."""


class ProtocolError(HilBenchError, ValueError):
    """A message, frame or header could not be decoded or is out of range."""


class LinkError(HilBenchError, ConnectionError):
    """The link to the plant (or camera) cannot be opened or went down.

    Connect refused or unreachable, the peer closed the connection, a broken pipe, a
    CAN bus that could not be opened or whose receiver failed. The message names the
    peer (``host:port`` or ``interface/channel``).
    """


class LinkTimeoutError(LinkError, TimeoutError):
    """The link is up but the peer did not answer within the timeout.

    No reply, no state or no camera frame arrived in time; the message gives the
    timeout in s (or ms).
    """


class StaleDataError(HilBenchError, RuntimeError):
    """An observation cannot be used at all (its time stamp is not a number).

    A merely stale observation (repeated or out of order) is not an error: drivers
    count it and hand it on, and the controller holds.
    """


class FeatureNotFoundError(HilBenchError, LookupError):
    """An image feature (hand marker or target) is not visible."""


class LimitError(HilBenchError, ValueError):
    """A command is not finite or violates a hard limit."""


class DeadlineError(HilBenchError, TimeoutError):
    """The control loop's deadline or a watchdog expired (not a silent link: that is
    :class:`LinkTimeoutError`)."""
