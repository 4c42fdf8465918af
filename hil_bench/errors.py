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
    ├── StaleDataError (RuntimeError)     an observation without a usable time stamp
    ├── FeatureNotFoundError (LookupError) a marker is not visible in the image
    ├── LimitError (ValueError)           a command that is not finite or not allowed
    └── DeadlineError (TimeoutError)      a deadline or watchdog expired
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
    """A deadline or a watchdog expired."""
