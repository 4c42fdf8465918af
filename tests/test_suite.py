"""hil-bench test: suites of scenarios as test cases, JUnit XML and Markdown reports."""

from __future__ import annotations

from pathlib import Path

import pytest
from junitparser import JUnitXml

from hil_bench.cli import main
from hil_bench.errors import ConfigError
from hil_bench.suite import collect_cases, run_suite, shipped_suite

SHIPPED = [
    "paper-circle",
    "paper-experiment",
    "paper-static",
    "flipped-sign",
    "target-outside",
]


def test_the_shipped_suite_is_the_paper_scenarios_and_the_known_failures() -> None:
    cases = collect_cases()
    assert [c.name for c in cases] == SHIPPED
    assert len(shipped_suite()) == 5


def test_seeds_and_drivers_multiply_the_cases() -> None:
    cases = collect_cases(["paper-static"], seeds=[1, 2, 3], drivers=["sim", "loopback"])
    assert len(cases) == 6
    assert cases[1].case_id == "paper-static[seed=1,driver=loopback]"


def test_a_suite_table_sets_seeds_and_drivers(tmp_path: Path) -> None:
    text = Path(shipped_suite()[2]).read_text()
    (tmp_path / "mine.toml").write_text(text + '\n[suite]\nseeds = [4, 5]\ndrivers = ["sim"]\n')
    cases = collect_cases([tmp_path])
    assert [c.case_id for c in cases] == [
        "paper-static[seed=4,driver=sim]",
        "paper-static[seed=5,driver=sim]",
    ]


def test_a_bad_path_or_a_repeated_case_is_refused_before_anything_runs(tmp_path: Path) -> None:
    with pytest.raises(ConfigError):
        collect_cases([tmp_path / "missing.toml"])
    with pytest.raises(ConfigError, match="no scenario files"):
        collect_cases([tmp_path])
    with pytest.raises(ConfigError, match="the same case twice"):
        collect_cases(["paper-static", "paper-static"])


def test_the_shipped_suite_passes_and_its_junit_report_reads_back(tmp_path: Path) -> None:
    junit = tmp_path / "junit.xml"
    results = run_suite(collect_cases(), tmp_path / "out", jobs=1, junit=junit)
    assert [r.passed for r in results] == [True] * 5
    report = JUnitXml.fromfile(str(junit))
    suites = list(report)
    assert len(suites) == 1
    suite = suites[0]
    assert (suite.tests, suite.failures, suite.errors) == (5, 0, 0)
    names = [case.name for case in suite]
    assert names == [f"{n}[seed=1,driver=sim]" for n in SHIPPED]
    table = (tmp_path / "out" / "results.md").read_text()
    assert "5 of 5 cases passed" in table


def test_a_failing_case_is_a_junit_failure_with_its_message(tmp_path: Path) -> None:
    strict = tmp_path / "strict.toml"
    text = (
        Path(shipped_suite()[2]).read_text().replace("settle_samples = 260", "settle_samples = 100")
    )
    strict.write_text(text)
    junit = tmp_path / "junit.xml"
    results = run_suite(collect_cases([strict]), tmp_path / "out", jobs=1, junit=junit)
    assert not results[0].passed
    suite = next(iter(JUnitXml.fromfile(str(junit))))
    assert (suite.tests, suite.failures) == (1, 1)
    case = next(iter(suite))
    assert "expect settle_samples: 216 <= 100 samples  FAIL" in case.result[0].message


def test_the_test_command_exits_0_when_every_case_passes_and_1_otherwise(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "a"
    assert main(["test", "paper-static", "--out", str(out), "--jobs", "1", "--no-progress"]) == 0
    assert "1 of 1 cases passed" in capsys.readouterr().out
    strict = tmp_path / "strict.toml"
    text = Path(shipped_suite()[2]).read_text()
    strict.write_text(
        text.replace("settle_samples = 260", "settle_samples = 100").replace(
            'name = "paper-static"', 'name = "strict-static"'
        )
    )
    command = ["test", "paper-static", str(strict), "--seeds", "1,2", "--jobs", "2"]
    code = main([*command, "--out", str(tmp_path / "b"), "--no-progress"])
    assert code == 1
    printed = capsys.readouterr().out
    assert "2 of 4 cases passed" in printed
    assert "FAIL  strict-static[seed=2,driver=sim]" in printed


def test_ctrl_c_cancels_the_cases_not_started_and_keeps_the_reports_of_those_done(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import hil_bench.suite as suite_module

    real = suite_module.run_case
    calls: list[str] = []

    def interrupted_on_the_second(case, out):  # type: ignore[no-untyped-def]
        calls.append(case.name)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(case, out)

    monkeypatch.setattr(suite_module, "run_case", interrupted_on_the_second)
    junit = tmp_path / "junit.xml"
    code = main(
        [
            "test",
            "--jobs",
            "1",
            "--out",
            str(tmp_path / "out"),
            "--junit",
            str(junit),
            "--no-progress",
        ]
    )
    assert code == 130
    assert len(calls) == 2  # the three cases after it never started
    assert "1 of 1 cases passed" in (tmp_path / "out" / "results.md").read_text()
    assert next(iter(JUnitXml.fromfile(str(junit)))).tests == 1
    assert "interrupted" in capsys.readouterr().out
