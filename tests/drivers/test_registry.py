"""Driver names and URIs: parsing, lazy import, errors naming the URI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from drivers.context import DriverContext
from drivers.lifecycle import DriverState
from drivers.loopback import LoopbackDriver
from drivers.registry import DriverEntry, Registry, default_registry, shipped_registry
from drivers.uri import DriverSpec, UriForm
from hil_bench.errors import ConfigError

DEFAULT_REGISTRY = shipped_registry()


def parse_driver_uri(uri: str) -> DriverSpec:
    return DEFAULT_REGISTRY.parse(uri)


def create_driver(uri: str, registry: Registry = DEFAULT_REGISTRY, **context: object):  # type: ignore[no-untyped-def]
    return registry.create(uri, DriverContext(**context))  # type: ignore[arg-type]


def test_the_default_registry_ships_four_schemes_as_strings() -> None:
    assert DEFAULT_REGISTRY.schemes == ("can", "loopback", "sim", "socket")
    targets = {e.scheme: e.target for e in DEFAULT_REGISTRY}
    assert targets == {
        "sim": "drivers.sim:SimDriver",
        "loopback": "drivers.loopback:LoopbackDriver",
        "socket": "drivers.socket:SocketDriver",
        "can": "drivers.can:CanDriver",
    }


@pytest.mark.parametrize(
    ("uri", "expected"),
    [
        ("sim", DriverSpec("sim", "sim")),
        ("  loopback ", DriverSpec("  loopback ", "loopback")),
        (
            "socket://127.0.0.1:5000",
            DriverSpec("socket://127.0.0.1:5000", "socket", host="127.0.0.1", port=5000),
        ),
        ("socket://[::1]:65535", DriverSpec("socket://[::1]:65535", "socket", "::1", 65535)),
        (
            "can://virtual/vcan0",
            DriverSpec("can://virtual/vcan0", "can", host="virtual", path="vcan0"),
        ),
        (
            "can://remote/ws://127.0.0.1:54701",
            DriverSpec(
                "can://remote/ws://127.0.0.1:54701", "can", "remote", path="ws://127.0.0.1:54701"
            ),
        ),
    ],
)
def test_uri_forms_parse(uri: str, expected: DriverSpec) -> None:
    assert parse_driver_uri(uri) == expected


def test_options_follow_a_question_mark() -> None:
    spec = parse_driver_uri("can://socketcan/can0?bitrate=500000&fd=0")
    assert (spec.host, spec.path) == ("socketcan", "can0")
    assert dict(spec.options) == {"bitrate": "500000", "fd": "0"}
    assert dict(parse_driver_uri("loopback?seed=3").options) == {"seed": "3"}
    assert dict(parse_driver_uri("loopback://?seed=3").options) == {"seed": "3"}


@pytest.mark.parametrize(
    "uri",
    [
        "",
        "robot",
        "ftp://host:21",
        "socket://127.0.0.1",
        "socket://127.0.0.1:0",
        "socket://127.0.0.1:70000",
        "socket://:5000",
        "socket://host:port",
        "can://virtual",
        "can:///vcan0",
        "sim://somewhere",
        "loopback?seed",
        "loopback?seed=1&seed=2",
    ],
)
def test_bad_uris_raise_config_error_naming_the_uri(uri: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_driver_uri(uri)
    assert repr(uri) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_create_driver_builds_an_unconfigured_loopback_with_options() -> None:
    d = create_driver("loopback?seed=3&noise_px=0.5", hand_start_px=(10.0, 20.0))
    assert isinstance(d, LoopbackDriver)
    assert d.state is DriverState.UNCONFIGURED
    with d:
        obs = d.read()
    assert obs.truth is not None
    assert obs.truth.hand_px_true == (10.0, 20.0)


@pytest.mark.parametrize("uri", ["loopback?colour=red", "loopback?seed=abc"])
def test_bad_driver_options_name_the_uri(uri: str) -> None:
    with pytest.raises(ConfigError, match="loopback"):
        create_driver(uri)


def test_a_missing_module_is_a_config_error() -> None:
    registry = DEFAULT_REGISTRY.with_entry(DriverEntry("ghost", "drivers.no_such_module:Ghost"))
    with pytest.raises(ConfigError, match="no_such_module"):
        registry.create("ghost")


def test_a_target_that_is_not_a_driver_is_a_config_error() -> None:
    registry = Registry([DriverEntry("bad", "drivers.types:Command")])
    with pytest.raises(ConfigError, match="not a Driver"):
        registry.create("bad")


def test_with_entry_returns_a_new_registry_and_leaves_the_default_alone() -> None:
    extra = DEFAULT_REGISTRY.with_entry(
        DriverEntry("mock", "drivers.loopback:LoopbackDriver", UriForm.NAME)
    )
    assert "mock" in extra.schemes
    assert "mock" not in DEFAULT_REGISTRY.schemes
    assert isinstance(create_driver("mock", registry=extra), LoopbackDriver)
    with pytest.raises(ConfigError, match="mock"):
        create_driver("mock")


def test_malformed_entries_are_refused() -> None:
    with pytest.raises(ConfigError):
        Registry([DriverEntry("not an identifier", "a:B")])
    with pytest.raises(ConfigError):
        Registry([DriverEntry("x", "no_colon")])


def test_choosing_a_driver_imports_no_other_transport() -> None:
    code = (
        "import sys, drivers; r = drivers.default_registry(); r.parse('can://virtual/vcan0');"
        "d = r.create('loopback');"
        "bad = [m for m in ('can', 'pybullet', 'drivers.sim', 'drivers.can', 'drivers.socket')"
        " if m in sys.modules]; print(bad)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == "[]"


def test_the_default_registry_adds_the_entry_point_group_but_never_replaces_a_shipped_scheme(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import drivers.registry as registry_module

    plugins = [
        DriverEntry("mycell", "drivers.loopback:LoopbackDriver"),
        DriverEntry("sim", "drivers.loopback:LoopbackDriver"),  # may not replace the shipped one
    ]
    monkeypatch.setattr(registry_module, "plugin_entries", lambda group="": plugins)
    default_registry.cache_clear()
    try:
        registry = default_registry()
        assert "mycell" in registry.schemes
        assert registry.entry("sim").target == "drivers.sim:SimDriver"
        # a plug-in's URI form comes from its class (UriForm.NAME for the loopback)
        assert isinstance(registry.create("mycell?seed=2"), LoopbackDriver)
    finally:
        default_registry.cache_clear()


def test_plugin_entries_reads_the_hil_bench_drivers_group() -> None:
    from drivers.registry import ENTRY_POINT_GROUP, plugin_entries

    assert ENTRY_POINT_GROUP == "hil_bench.drivers"
    assert all(isinstance(e, DriverEntry) for e in plugin_entries())


class ThirdPartyDriver(LoopbackDriver):
    """A driver from "another package": registered through the API, nothing installed."""

    name = "thirdparty"


def test_a_driver_registered_through_the_api_passes_the_contract_and_runs_a_scenario(
    tmp_path: Path,
) -> None:
    from drivers.contract import check_driver
    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario

    registry = default_registry().with_entry(
        DriverEntry("thirdparty", f"{__name__}:ThirdPartyDriver")
    )
    check_driver(lambda: registry.create("thirdparty?seed=4"))
    scenario, _ = load_scenario("paper-static", ['run.driver="thirdparty"', "run.duration_s=0.4"])
    result = run_scenario(scenario, tmp_path, figures=False, registry=registry)
    assert result.reason == "duration"
    assert result.summary.samples - result.summary.probe_samples == 20
