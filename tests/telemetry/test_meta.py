"""The run's ``meta.json``: written whole, JSON-ready conversions, versions."""

from __future__ import annotations

import json
import math
import os
import platform
import re
from pathlib import Path

import numpy as np
import pytest

import hil_bench
from hil_bench.errors import ConfigError, ProtocolError
from hil_bench.telemetry import META_FILENAME, collect_versions, read_run_meta, write_run_meta

MAIN_PACKAGES = (
    "hil-bench",
    "numpy",
    "pybullet",
    "opencv-python-headless",
    "python-can",
    "pydantic",
    "pillow",
)


def test_the_meta_is_written_beside_the_log_and_reads_back(tmp_path: Path) -> None:
    meta = {"scenario": "paper-static", "seed": 1, "mode": "lockstep", "period_s": 0.02}
    path = write_run_meta(tmp_path, meta)
    assert path == tmp_path / META_FILENAME
    assert read_run_meta(tmp_path) == meta
    assert json.loads(path.read_text(encoding="utf-8")) == meta
    assert sorted(p.name for p in tmp_path.iterdir()) == [META_FILENAME]  # no temporary left


def test_a_missing_run_folder_is_created(tmp_path: Path) -> None:
    folder = tmp_path / "runs" / "paper-static" / "20260101-000000"
    write_run_meta(str(folder), {"seed": 2})
    assert read_run_meta(folder) == {"seed": 2}


def test_keys_are_sorted_so_the_same_meta_gives_the_same_bytes(tmp_path: Path) -> None:
    a = write_run_meta(tmp_path / "a", {"seed": 1, "driver": "sim", "nested": {"b": 2, "a": 1}})
    b = write_run_meta(tmp_path / "b", {"nested": {"a": 1, "b": 2}, "driver": "sim", "seed": 1})
    text = a.read_text(encoding="utf-8")
    assert text == b.read_text(encoding="utf-8")
    assert text.endswith("}\n")
    assert text.index('"driver"') < text.index('"nested"') < text.index('"seed"')
    assert text.index('"a"') < text.index('"b"')


def test_paths_numpy_values_tuples_and_sets_are_made_json(tmp_path: Path) -> None:
    write_run_meta(
        tmp_path,
        {
            "out_dir": tmp_path / "run",
            "gain": np.float32(0.5),
            "count": np.int64(7),
            "flag": np.bool_(True),
            "jacobian": np.array([[0.47, 0.1], [0.1, 0.47]]),
            "pairing": ("+x", "-y"),
            "tags": {"b", "a", "c"},
        },
    )
    meta = read_run_meta(tmp_path)
    assert meta["out_dir"] == str(tmp_path / "run")
    assert meta["gain"] == 0.5
    assert meta["count"] == 7
    assert meta["flag"] is True
    np.testing.assert_allclose(meta["jacobian"], [[0.47, 0.1], [0.1, 0.47]], rtol=0, atol=0)
    assert meta["pairing"] == ["+x", "-y"]
    assert meta["tags"] == ["a", "b", "c"]


def test_a_nan_summary_value_reads_back_as_nan(tmp_path: Path) -> None:
    write_run_meta(tmp_path, {"summary": {"e2e_latency_p50_ms": math.nan}})
    assert math.isnan(read_run_meta(tmp_path)["summary"]["e2e_latency_p50_ms"])


def test_a_value_that_is_not_json_ready_is_refused_and_the_old_file_is_kept(
    tmp_path: Path,
) -> None:
    write_run_meta(tmp_path, {"seed": 1})
    before = (tmp_path / META_FILENAME).read_bytes()
    with pytest.raises(ConfigError, match=r"run meta value .*: type object is not JSON-ready"):
        write_run_meta(tmp_path, {"seed": 2, "driver": object()})
    assert (tmp_path / META_FILENAME).read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [META_FILENAME]


def test_the_file_is_replaced_whole_never_written_in_place(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    write_run_meta(tmp_path, {"seed": 1})

    def failing_replace(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> None:
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk gone"):
        write_run_meta(tmp_path, {"seed": 2, "summary": {"rms_error_px": 1.5}})
    # the new text went to a temporary file; the run's meta.json is still the old, whole one
    assert read_run_meta(tmp_path) == {"seed": 1}


def test_a_second_write_replaces_the_first(tmp_path: Path) -> None:
    write_run_meta(tmp_path, {"seed": 1, "stop_reason": None})
    write_run_meta(tmp_path, {"seed": 1, "stop_reason": "duration", "wall_s": 0.5})
    assert read_run_meta(tmp_path) == {"seed": 1, "stop_reason": "duration", "wall_s": 0.5}


@pytest.mark.parametrize(
    ("text", "message"),
    [("{not json", "not valid JSON"), ("[1, 2]", "top level is list, not an object")],
)
def test_a_meta_file_that_is_not_a_json_object_is_a_protocol_error(
    tmp_path: Path, text: str, message: str
) -> None:
    (tmp_path / META_FILENAME).write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolError, match=message):
        read_run_meta(tmp_path)


def test_the_versions_name_python_the_platform_and_the_main_packages() -> None:
    versions = collect_versions()
    assert set(versions) == {"python", "platform", *MAIN_PACKAGES}
    assert versions["python"] == platform.python_version()
    assert versions["platform"] == platform.platform()
    assert versions["hil-bench"] == hil_bench.__version__
    assert versions["numpy"] == np.__version__
    assert all(versions[name] != "not installed" for name in MAIN_PACKAGES)
    assert all(re.fullmatch(r"\d+(\.\d+)+.*", versions[name]) for name in MAIN_PACKAGES)


def test_a_package_that_is_not_installed_is_reported_as_such() -> None:
    versions = collect_versions(["numpy", "no-such-package-hil-bench-test"])
    assert versions["no-such-package-hil-bench-test"] == "not installed"
    assert versions["numpy"] == np.__version__
    assert set(versions) == {"python", "platform", "numpy", "no-such-package-hil-bench-test"}


def test_the_versions_are_json_ready(tmp_path: Path) -> None:
    versions = collect_versions()
    write_run_meta(tmp_path, {"versions": versions})
    assert read_run_meta(tmp_path)["versions"] == versions
