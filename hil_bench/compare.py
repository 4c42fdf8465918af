"""ADRC against the baselines, on the same bench: controllers x cases x seeds.

``hil-bench compare --controllers adrc,broyden --cases static,circle --seeds 3`` runs
every cell (one lockstep scenario run: a case's scenario and overrides, a
controller's overrides, a seed) in parallel, and writes:

* ``compare.csv`` -- one row per cell: success (under the supervisor, by the case's
  rule), samples to the threshold, the approach's IAE, tail RMS error, RMS and peak
  command speed, the failure reason, the run folder;
* ``compare.md`` -- per case and controller over the seeds: success rate and the
  medians;
* ``case-NAME.png`` -- per case, the error against time for every controller (the
  first seed), and the Jacobian estimates against the true J for the laws that
  estimate one.

A **controller** is a named entry of a controllers file (TOML: ``kind`` and its
parameter table, or ADRC overrides; ``hil-bench tune`` writes one, and
``hil_bench/controllers/tuned.toml`` holds the committed tuning), or a bare kind with
its defaults. A **case** is one of :data:`CASES` or an entry of a cases file
(``[[case]]`` with ``name``, ``scenario``, ``set``, optional ``track_px``). The
cases' expectations are cleared (they are the ADRC's reproduction targets); the
supervisor stays on.
"""

from __future__ import annotations

import csv
import math
import statistics
import sys
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError
from hil_bench.executors import local_pool

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CASES",
    "TUNED_FILE",
    "Case",
    "ControllerEntry",
    "compare",
    "load_cases",
    "load_controllers",
    "run_cell",
]

#: the committed tuning (``hil-bench tune``'s output, docs/baselines.md)
TUNED_FILE = Path(__file__).resolve().parent / "controllers" / "tuned.toml"
CSV_COLUMNS = (
    "case",
    "controller",
    "seed",
    "success",
    "failure",
    "samples_to_threshold",
    "iae_px_s",
    "tail_rms_px",
    "final_error_px",
    "rms_speed_mm_s",
    "peak_speed_mm_s",
    "out_dir",
)


@dataclass(frozen=True)
class Case:
    """One comparison case: a shipped scenario and overrides.

    ``track_px``: for a moving target, success is a tail RMS error under it (a
    tracking lag never settles inside the threshold); None: settled inside the
    scenario's threshold.
    """

    name: str
    scenario: str
    overrides: tuple[str, ...] = ()
    track_px: float | None = None
    description: str = ""


@dataclass(frozen=True)
class ControllerEntry:
    """One compared controller: a name and its scenario overrides."""

    name: str
    kind: str
    overrides: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)


def same_task_px(camera: Sequence[str]) -> tuple[tuple[float, float], tuple[float, float]]:
    """Where ``paper-static``'s start and target work-plane points (those the
    ``workcell`` camera sees at (0, 0) and (200, -100) px) appear, px, in the camera the
    ``camera`` overrides give. The camera model sets the task up; no controller sees it."""
    from hil_bench.scenarios import load_scenario
    from hil_bench.vision.camera import CameraModel

    workcell = CameraModel.from_preset("workcell")
    start_mm = workcell.backproject_px((0.0, 0.0), 0.0)
    target_mm = workcell.backproject_px((200.0, -100.0), 0.0)
    scenario, _ = load_scenario("paper-static", list(camera))
    model = scenario.plant.camera_model()
    return (
        model.project_point_mm(tuple(float(v) for v in start_mm)),
        model.project_point_mm(tuple(float(v) for v in target_mm)),
    )


def _same_task(camera: str) -> tuple[str, ...]:
    """``paper-static``'s task seen by ``camera``, as overrides."""
    s, t = same_task_px([camera])
    return (
        camera,
        f"plant.hand_start_px=[{s[0]:.3f}, {s[1]:.3f}]",
        f"plant.target.position_px=[{t[0]:.3f}, {t[1]:.3f}]",
    )


def _cases() -> dict[str, Case]:
    jump = (
        'plant.target={kind="jumps", positions_px=[[113.0, 108.0], [184.0, 212.0]], '
        "at_samples=[0, 10]}"
    )
    cases = [
        Case("static", "paper-static", (), None, "Figs. 2-4: Table I, (0,0) to (200,-100)"),
        Case("circle", "paper-circle", (), 20.0, "Fig. 5: the circle of eq. (42)"),
        Case("experiment", "paper-experiment", (), None, "Figs. 6-8: Tables II/III, 10 ms"),
        Case("roll-90", "paper-static", (), None, "the camera turned 90 deg"),
        Case("tilt-30", "paper-static", (), None, "the camera tilted 30 deg"),
        Case("mirrored", "paper-static", ("plant.camera.mirrored=true",), None, "a mirror"),
        Case("kuka", "paper-static", ("plant.robot=kuka_iiwa",), None, "the KUKA iiwa"),
        Case("latency-40", "paper-static", ('faults.camera_latency="40ms"',), None, "40 ms"),
        Case("latency-80", "paper-static", ('faults.camera_latency="80ms"',), None, "80 ms"),
        Case("drop-10", "paper-static", ("faults.frame_drop_rate=0.1",), None, "10 % frames"),
        Case(
            "noise-3x",
            "paper-static",
            # the probe needs a step the noise does not swamp (not a controller gain)
            ("plant.noise.sigma_px=5.0", "plant.noise.clip_px=15.0", "controller.probe.step_mm=40"),
            None,
            "image noise 3x (sigma 5 px, clip 15 px), the probe stepping 40 mm",
        ),
        Case(
            "jump",
            "paper-static",
            (jump, "plant.hand_start_px=[17.0, 4.0]"),
            None,
            "Fig. 8's jump at sample 10, Table I, 20 ms",
        ),
        Case(
            "far-start",
            "paper-static",
            ("plant.hand_start_px=[-150.0, 150.0]",),
            None,
            "the hand starting 430 px from the target (tuned: 224 px)",
        ),
    ]
    return {c.name: c for c in cases}


#: the built-in cases (the paper's three scenarios and the issue's variations)
CASES: dict[str, Case] = _cases()
_LAZY_CAMERAS = {"roll-90": "plant.camera.roll_deg=90", "tilt-30": "plant.camera.tilt_x_deg=30"}


def _resolved(case: Case) -> Case:
    """A case with its camera-dependent overrides worked out (the same task)."""
    camera = _LAZY_CAMERAS.get(case.name)
    if camera is None or case.overrides:
        return case
    return Case(case.name, case.scenario, _same_task(camera), case.track_px, case.description)


def load_cases(spec: str) -> list[Case]:
    """Comma-separated case names (:data:`CASES`), or a TOML cases file."""
    path = Path(spec)
    if path.suffix == ".toml" or path.is_file():
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{path}: cannot read the cases file: {exc}") from None
        entries = data.get("case")
        if not isinstance(entries, list) or not entries:
            raise ConfigError(f"{path}: needs [[case]] tables")
        cases = []
        for i, entry in enumerate(entries):
            if not isinstance(entry, dict) or "name" not in entry or "scenario" not in entry:
                raise ConfigError(f"{path}: case {i + 1} needs a name and a scenario")
            overrides = entry.get("set", [])
            if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
                raise ConfigError(f"{path}: case {entry['name']!r}: set must be a list of strings")
            track = entry.get("track_px")
            cases.append(
                Case(
                    str(entry["name"]),
                    str(entry["scenario"]),
                    tuple(overrides),
                    None if track is None else float(track),
                    str(entry.get("description", "")),
                )
            )
        return cases
    names = [n.strip() for n in spec.split(",") if n.strip()]
    unknown = [n for n in names if n not in CASES]
    if unknown or not names:
        raise ConfigError(
            f"--cases: unknown case {unknown[0] if unknown else spec!r}; "
            f"known: {', '.join(CASES)} (or a .toml cases file)"
        )
    return [_resolved(CASES[n]) for n in names]


def _table_literal(table: dict[str, Any]) -> str:
    return "{" + ", ".join(f"{k} = {float(v)!r}" for k, v in table.items()) + "}"


def controller_entry(name: str, table: dict[str, Any], where: str) -> ControllerEntry:
    """A controllers-file entry -> its overrides (``kind`` plus its parameter table, or
    for the ADRC ``x``/``y`` tables of AxisParams fields)."""
    from hil_bench.controllers.kinds import KINDS, law_params

    kind = table.get("kind", name)
    if kind not in KINDS:
        raise ConfigError(f"{where}: [{name}] kind = {kind!r}: known kinds {', '.join(KINDS)}")
    overrides = [f'controller.kind="{kind}"']
    if kind == "adrc" and "preset" in table:
        overrides.append(f'controller.preset="{table["preset"]}"')
    if kind == "adrc":
        for axis in ("x", "y"):
            values = table.get(axis, {})
            if not isinstance(values, dict):
                raise ConfigError(f"{where}: [{name}.{axis}] must be a table")
            overrides += [f"controller.{axis}.{k}={float(v)!r}" for k, v in values.items()]
    else:
        params = table.get("params", {})
        if not isinstance(params, dict):
            raise ConfigError(f"{where}: [{name}.params] must be a table")
        law_params(kind, params, f"{where}: [{name}.params]")  # refused here, not in a worker
        if params:
            overrides.append(f"controller.{kind}={_table_literal(params)}")
    meta = {k: v for k, v in table.items() if k not in ("kind", "params", "x", "y", "preset")}
    return ControllerEntry(name, kind, tuple(overrides), meta)


def load_controllers(names: str, path: Path | None = None) -> list[ControllerEntry]:
    """Comma-separated names: entries of the controllers file ``path`` (default: the
    committed tuning), or bare kinds with their defaults."""
    from hil_bench.controllers.kinds import KINDS

    source = path or TUNED_FILE
    table: dict[str, Any] = {}
    if source.is_file():
        try:
            table = tomllib.loads(source.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"{source}: {exc}") from None
    elif path is not None:
        raise ConfigError(f"{path}: no such controllers file")
    entries = []
    for name in [n.strip() for n in names.split(",") if n.strip()]:
        if name in table:
            entries.append(controller_entry(name, table[name], str(source)))
        elif name in KINDS:
            entries.append(ControllerEntry(name, name, (f'controller.kind="{name}"',)))
        else:
            known = ", ".join([*table, *(k for k in KINDS if k not in table)])
            raise ConfigError(f"--controllers: unknown controller {name!r}; known: {known}")
    if not entries:
        raise ConfigError("--controllers: give at least one")
    return entries


def cell_overrides(case: Case, controller: ControllerEntry, seed: int) -> list[str]:
    """The scenario overrides of one cell."""
    return [
        *case.overrides,
        *controller.overrides,
        f"run.seed={seed}",
        "expect={}",
        "run.time_mode=lockstep",
    ]


def approach_speed_mm_s(columns: Mapping[str, Any]) -> Any:
    """The commanded hand speed of each approach row (sample >= 0) of a run log, mm/s."""
    import numpy as np

    approach = np.asarray(columns["sample"]) >= 0
    squared = sum(
        np.nan_to_num(np.asarray(columns[f"cmd_v{a}_mm_s"], dtype=float)) ** 2 for a in "xyz"
    )
    return np.sqrt(squared)[approach]


def run_cell(case: Case, controller: ControllerEntry, seed: int, out_dir: str) -> dict[str, Any]:
    """One cell (in a worker process): its row of ``compare.csv``."""
    import numpy as np

    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario

    scenario, path = load_scenario(case.scenario, cell_overrides(case, controller, seed))
    result = run_scenario(scenario, out_dir, base_dir=path.parent, figures=False)
    summary = result.summary
    speed = approach_speed_mm_s(result.columns)
    if result.stop is not None:
        failure, success = result.stop.reason, False
    elif case.track_px is not None:
        tail = summary.rms_error_tail_px
        success = tail is not None and tail < case.track_px
        failure = "" if success else f"tail RMS over {case.track_px:g} px"
    else:
        success = summary.samples_to_settle is not None
        failure = "" if success else "not settled"
    return {
        "case": case.name,
        "controller": controller.name,
        "seed": seed,
        "success": success,
        "failure": failure,
        "samples_to_threshold": summary.samples_to_threshold,
        "iae_px_s": summary.iae_px_s,
        "tail_rms_px": summary.rms_error_tail_px,
        "final_error_px": summary.final_error_px,
        "rms_speed_mm_s": float(np.sqrt(np.mean(speed**2))) if speed.size else None,
        "peak_speed_mm_s": float(speed.max()) if speed.size else None,
        "out_dir": out_dir,
    }


def compare(
    controllers: Sequence[ControllerEntry],
    cases: Sequence[Case],
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    jobs: int | None = None,
    executor: Executor | None = None,
    progress: bool = True,
    plots: bool = True,
) -> list[dict[str, Any]]:
    """Run every cell; write ``compare.csv``, ``compare.md`` and the plots; return the rows."""
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cells = [(case, c, seed) for case in cases for c in controllers for seed in seeds]
    own = executor is None
    pool: Executor = executor or local_pool(jobs)
    rows: list[dict[str, Any] | None] = [None] * len(cells)
    try:
        futures = {
            pool.submit(
                run_cell, case, c, seed, str(out / "runs" / case.name / f"{c.name}-seed{seed}")
            ): i
            for i, (case, c, seed) in enumerate(cells)
        }
        for future in tqdm(
            as_completed(futures), total=len(futures), desc="compare", unit="run",
            disable=not progress,
        ):  # fmt: skip
            i = futures[future]
            try:
                rows[i] = future.result()
            except Exception as exc:  # one cell's error is its row's failure; the rest go on
                case, c, seed = cells[i]
                rows[i] = {
                    "case": case.name,
                    "controller": c.name,
                    "seed": seed,
                    "success": False,
                    "failure": f"error: {type(exc).__name__}: {exc}".splitlines()[0],
                }
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
        done = [r for r in rows if r is not None]
        _write_csv(out / "compare.csv", done)
        _write_markdown(out / "compare.md", done, cases, controllers)
    if plots:
        for case in cases:
            _plot_case(out / f"case-{case.name}.png", case, controllers, min(seeds), out)
    return [r for r in rows if r is not None]


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return str(value)


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    with path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, CSV_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _cell(row.get(k)) for k in CSV_COLUMNS})


def _median(values: Sequence[Any]) -> float | None:
    numbers = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return statistics.median(numbers) if numbers else None


def summary_table(
    rows: Sequence[dict[str, Any]], cases: Sequence[Case], controllers: Sequence[ControllerEntry]
) -> list[dict[str, Any]]:
    """Per case and controller over the seeds: success rate, medians, failure reasons."""
    out = []
    for case in cases:
        for c in controllers:
            cell = [r for r in rows if r["case"] == case.name and r["controller"] == c.name]
            if not cell:
                continue
            failures = sorted({r["failure"] for r in cell if r["failure"]})
            out.append(
                {
                    "case": case.name,
                    "controller": c.name,
                    "success": sum(bool(r["success"]) for r in cell) / len(cell),
                    "runs": len(cell),
                    **{
                        k: _median([r[k] for r in cell])
                        for k in (
                            "samples_to_threshold",
                            "iae_px_s",
                            "tail_rms_px",
                            "rms_speed_mm_s",
                            "peak_speed_mm_s",
                        )
                    },
                    "failures": ", ".join(failures),
                }
            )
    return out


def _fmt(value: float | None, digits: int = 1) -> str:
    return "\u2013" if value is None else f"{value:.{digits}f}"


def _write_markdown(
    path: Path,
    rows: Sequence[dict[str, Any]],
    cases: Sequence[Case],
    controllers: Sequence[ControllerEntry],
) -> None:
    lines = [
        "| case | controller | success | samples to 10 px | IAE px·s | tail RMS px "
        "| RMS speed mm/s | peak speed mm/s | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary_table(rows, cases, controllers):
        reached = r["samples_to_threshold"]
        lines.append(
            f"| {r['case']} | {r['controller']} | {r['success'] * r['runs']:.0f}/{r['runs']} "
            f"| {_fmt(reached, 0)} | {_fmt(r['iae_px_s'], 0)} | {_fmt(r['tail_rms_px'], 2)} "
            f"| {_fmt(r['rms_speed_mm_s'])} | {_fmt(r['peak_speed_mm_s'])} | {r['failures']} |"
        )
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _plot_case(
    path: Path, case: Case, controllers: Sequence[ControllerEntry], seed: int, out: Path
) -> None:
    import numpy as np

    from hil_bench.controllers.law import JACOBIAN_COLUMNS, TRUE_JACOBIAN_COLUMNS
    from hil_bench.telemetry import read_run_log
    from hil_bench.telemetry.chart import Chart
    from hil_bench.telemetry.figures import envelope

    chart = Chart(11, 4, dpi=100, tick_fontsize=9)
    cells = chart.grid(1, 2, left=0.07, right=0.98, bottom=0.13, top=0.91, wspace=0.2)
    error_ax, jac_ax = (chart.panel(*cell) for cell in cells[0])
    drawn_jacobian = False
    for k, c in enumerate(controllers):
        log = out / "runs" / case.name / f"{c.name}-seed{seed}" / "run.csv"
        if not log.is_file():
            continue
        columns = read_run_log(log)
        approach = np.asarray(columns["sample"]) >= 0
        t_s = np.asarray(columns["t_s"], dtype=float)[approach]
        error_name = "true_error_px" if "true_error_px" in columns else "error_px"
        error = np.asarray(columns[error_name], dtype=float)[approach]
        color = f"C{k % 10}"
        error_ax.plot(*envelope(t_s, error), label=c.name, linewidth=0.9, color=color)
        estimate = [np.asarray(columns[n], dtype=float)[approach] for n in JACOBIAN_COLUMNS]
        if any(np.isfinite(e).any() for e in estimate):
            for name, values, style in zip(
                ("xx", "xy", "yx", "yy"),
                (estimate[0], estimate[1], estimate[3], estimate[4]),
                ("-", "--", ":", "-."),
                strict=True,
            ):
                jac_ax.plot(*envelope(t_s, values), linestyle=style, color=color, linewidth=0.8,
                            label=f"{c.name} J{name}")  # fmt: skip
            drawn_jacobian = True
            true_j = [np.asarray(columns[n], dtype=float)[approach] for n in TRUE_JACOBIAN_COLUMNS]
            for values in (true_j[0], true_j[1], true_j[3], true_j[4]):
                jac_ax.plot(*envelope(t_s, values), color="k", linewidth=0.6, alpha=0.6)
    error_ax.log_y()
    error_ax.xlabel("t (s, after the probe)")
    error_ax.ylabel("image error (px)")
    error_ax.title(f"{case.name}: error, seed {seed}", fontsize=9)
    error_ax.grid()
    error_ax.legend(fontsize=7)
    jac_ax.title("Jacobian estimates (px/mm) against the true J (black)", fontsize=9)
    jac_ax.xlabel("t (s)")
    jac_ax.grid()
    if drawn_jacobian:
        jac_ax.legend(fontsize=6, ncol=2)
    else:
        jac_ax.text(0.5, 0.5, "no Jacobian estimate", x_in="axes", y_in="axes", ha="center")
    chart.save(path)
