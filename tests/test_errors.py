"""The error tree: every leaf is a HilBenchError and the builtin it is a kind of."""

from __future__ import annotations

import pytest

from hil_bench.errors import (
    BusyError,
    ConfigError,
    DeadlineError,
    FeatureNotFoundError,
    HilBenchError,
    LifecycleError,
    LimitError,
    LinkError,
    LinkTimeoutError,
    ParameterError,
    ProtocolError,
    ScenarioError,
    StaleDataError,
)


@pytest.mark.parametrize(
    ("error", "builtin"),
    [
        (ConfigError, ValueError),
        (ParameterError, ValueError),
        (ScenarioError, ValueError),
        (LifecycleError, RuntimeError),
        (BusyError, RuntimeError),
        (ProtocolError, ValueError),
        (LinkError, ConnectionError),
        (LinkTimeoutError, TimeoutError),
        (StaleDataError, RuntimeError),
        (FeatureNotFoundError, LookupError),
        (LimitError, ValueError),
        (DeadlineError, TimeoutError),
    ],
)
def test_each_leaf_is_a_hil_bench_error_and_its_builtin(
    error: type[HilBenchError], builtin: type[Exception]
) -> None:
    assert issubclass(error, HilBenchError)
    assert issubclass(error, builtin)


def test_a_link_timeout_is_a_link_error_a_connection_error_and_a_timeout() -> None:
    exc = LinkTimeoutError("no reply from the plant server 127.0.0.1:5000 in 0.05 s")
    for kind in (LinkError, HilBenchError, ConnectionError, TimeoutError, OSError):
        assert isinstance(exc, kind)
    assert str(exc) == "no reply from the plant server 127.0.0.1:5000 in 0.05 s"
    with pytest.raises(LinkError):
        raise exc


def test_link_errors_are_neither_protocol_nor_deadline_errors() -> None:
    """A malformed message, a dead link and the loop's deadline are told apart."""
    assert not issubclass(LinkError, ValueError | ProtocolError)
    assert not issubclass(LinkTimeoutError, DeadlineError)
    assert not issubclass(ProtocolError, OSError)
    assert not issubclass(LinkError, TimeoutError)
