"""PNG figures of a run, laid out as the paper's Figs. 2-8.

They are drawn with :mod:`hil_bench.telemetry.chart` (Pillow), with fixed margins:
a ``paper-static`` run's five figures take about 0.2 s (docs/telemetry.md).

Which figures a scenario gets (``kind`` of :func:`write_figures`):

========== =============================================================
static     ``fig2_x.png``, ``fig3_y.png`` (Figs. 2, 3), ``fig4_trajectory.png``
circle     ``fig5_tracking.png`` (Fig. 5)
experiment ``fig6_input_output.png``, ``fig7_control.png``, ``fig8_trajectory.png``
========== =============================================================

Every kind also gets ``timing.png`` (loop period and stage durations) when the
log has them. The horizontal axis is the sample number for ``experiment``
(Figs. 6-8 are in samples) and run time ``t_s`` otherwise; a run that probed for
its control directions first has the probe before 0, shaded. A column that is
missing or blank (ground truth on a real robot) only removes its trace.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hil_bench.errors import ConfigError
from hil_bench.telemetry.chart import Chart, Panel, write_png
from hil_bench.types import FloatArray

__all__ = ["FIGURE_COLUMNS", "FIGURE_KINDS", "FigureKind", "write_figures", "write_probe_figure"]

FigureKind = Literal["static", "circle", "experiment"]

#: File names (without ``.png``) each kind writes, besides ``timing``.
FIGURE_KINDS: Final[dict[str, tuple[str, ...]]] = {
    "static": ("fig2_x", "fig3_y", "fig4_trajectory"),
    "circle": ("fig5_tracking",),
    "experiment": ("fig6_input_output", "fig7_control", "fig8_trajectory"),
}

#: the run-log columns :func:`write_figures` and :func:`write_probe_figure` read
#: (``read_run_log(path, columns)``)
FIGURE_COLUMNS: Final = frozenset(
    {
        "sample", "t_s",
        "hand_x_px", "hand_y_px", "ref_x_px", "ref_y_px",
        "true_hand_x_px", "true_hand_y_px", "true_ref_x_px", "true_ref_y_px",
        "td_x1_x_px", "td_x1_y_px", "eso_z1_x_px", "eso_z1_y_px",
        "eso_z2_x_px_s", "eso_z2_y_px_s", "dist_true_x_px_s", "dist_true_y_px_s",
        "u_x_mm_s", "u_y_mm_s",
        "period_s", "t_acquire_s", "t_detect_s", "t_control_s", "t_send_s",
    }
)  # fmt: skip

_ANNOTATE_MAX_SAMPLES: Final = 40


class _Run:
    """The columns as float arrays, with blank columns treated as absent."""

    def __init__(self, columns: Mapping[str, ArrayLike], by_sample: bool) -> None:
        self._columns = columns
        lengths = {np.asarray(v).reshape(-1).shape[0] for v in columns.values()}
        if len(lengths) > 1:
            raise ConfigError(f"run log columns: unequal lengths {sorted(lengths)}")
        self.n: int = lengths.pop() if lengths else 0
        t_s = self.get("t_s")
        sample = self.get("sample")
        if by_sample or t_s is None:
            self.x = sample if sample is not None else np.arange(self.n, dtype=np.float64)
            self.x_label = "sample"
        else:
            self.x, self.x_label = t_s, "t (s)"

    def get(self, name: str) -> FloatArray | None:
        if name not in self._columns:
            return None
        values = np.asarray(self._columns[name], dtype=np.float64).reshape(-1)
        return values if np.isfinite(values).any() else None

    def noise(self, axis: str) -> FloatArray | None:
        """w: measured minus true hand position, px (None if not logged or all zero)."""
        hand, true = self.get(f"hand_{axis}_px"), self.get(f"true_hand_{axis}_px")
        if hand is None or true is None:
            return None
        w = hand - true
        return w if np.nanmax(np.abs(w)) > 0 else None


MAX_LINE_POINTS = 4000
"""A signal longer than this is drawn as its envelope: each of ``MAX_LINE_POINTS / 2``
consecutive stretches by its lowest and highest sample, in order. A figure is 1000-1600
pixels wide, so the eye cannot tell the difference, and a 1200 s run's figures draw
4 000 points a line instead of 60 000."""


def envelope(
    x: FloatArray, y: FloatArray, max_points: int = MAX_LINE_POINTS
) -> tuple[FloatArray, FloatArray]:
    """``(x, y)`` cut to at most ``max_points`` samples that keep every stretch's
    extremes (shape ``(n,)`` each; NaN samples count as neither extreme)."""
    n = y.shape[0]
    if n <= max_points:
        return x, y
    buckets = max_points // 2
    size = -(-n // buckets)
    padded = np.full(buckets * size, np.nan)
    padded[:n] = y
    rows = padded.reshape(buckets, size)
    nan = np.isnan(rows)
    base = np.arange(buckets) * size
    low = np.argmin(np.where(nan, np.inf, rows), axis=1) + base
    high = np.argmax(np.where(nan, -np.inf, rows), axis=1) + base
    index = np.minimum(np.sort(np.stack([low, high], axis=1), axis=1).reshape(-1), n - 1)
    return x[index], y[index]


def _thinned(n: int, max_points: int = MAX_LINE_POINTS) -> NDArray[np.intp]:
    """Indices of at most ``max_points`` evenly spread samples of ``n``, the ends kept."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(np.intp))


def _line(ax: Panel, x: FloatArray, y: FloatArray | None, label: str, **style: Any) -> bool:
    if y is None:
        return False
    x, y = envelope(x, y)
    ax.plot(x, y, label=label, **style)
    return True


def _shade_probe(ax: Panel, run: _Run) -> None:
    """Grey the probe's part of a time or sample axis (before 0: the approach's start)."""
    if run.n and float(np.nanmin(run.x)) < 0.0:
        ax.axvspan(float(np.nanmin(run.x)), 0.0, color="0.9", label="probe")


def _finish(ax: Panel, drawn: bool, title: str, x_label: str, y_label: str) -> None:
    ax.title(title, fontsize=9)
    ax.xlabel(x_label, fontsize=8)
    ax.ylabel(y_label, fontsize=8)
    ax.grid()
    if drawn:
        ax.legend(fontsize=7, loc="best")
    else:
        ax.text(0.5, 0.5, "not logged", x_in="axes", y_in="axes", ha="center", va="center")


def _io(ax: Panel, run: _Run, axis: str, title: str) -> None:
    """Input p*, output p (measured; true dashed) and noise w."""
    style = {"marker": "o", "markersize": 3} if run.x_label == "sample" else {}
    drawn = _line(ax, run.x, run.get(f"ref_{axis}_px"), "input p*", color="C0", **style)
    drawn |= _line(ax, run.x, run.get(f"hand_{axis}_px"), "output p", color="C1", **style)
    drawn |= _line(
        ax,
        run.x,
        run.get(f"true_hand_{axis}_px"),
        "p (true)",
        color="C1",
        linestyle="--",
        linewidth=0.8,
    )
    drawn |= _line(ax, run.x, run.noise(axis), "disturbance w", color="C2", linewidth=0.6)
    _shade_probe(ax, run)
    _finish(ax, drawn, title, run.x_label, f"{axis} (px)")


def _control(ax: Panel, run: _Run, axis: str, title: str) -> None:
    style = {"marker": "o", "markersize": 3} if run.x_label == "sample" else {}
    drawn = _line(ax, run.x, run.get(f"u_{axis}_mm_s"), f"u{axis}", color="C3", **style)
    _shade_probe(ax, run)
    _finish(ax, drawn, title, run.x_label, f"u{axis} (mm/s)")


def _td(ax: Panel, run: _Run, axis: str, title: str) -> None:
    drawn = _line(ax, run.x, run.get(f"ref_{axis}_px"), "input p*", color="C0")
    drawn |= _line(ax, run.x, run.get(f"td_x1_{axis}_px"), "TD x1", color="C4", linestyle="--")
    _shade_probe(ax, run)
    _finish(ax, drawn, title, run.x_label, f"{axis} (px)")


def _eso_state(ax: Panel, run: _Run, axis: str, title: str) -> None:
    drawn = _line(ax, run.x, run.get(f"hand_{axis}_px"), "p", color="C1")
    drawn |= _line(ax, run.x, run.get(f"eso_z1_{axis}_px"), "ESO z1", color="C5", linestyle="--")
    _shade_probe(ax, run)
    _finish(ax, drawn, title, run.x_label, f"{axis} (px)")


def _eso_dist(ax: Panel, run: _Run, axis: str, title: str) -> None:
    drawn = _line(
        ax,
        run.x,
        run.get(f"dist_true_{axis}_px_s"),
        "true disturbance a",
        color="C2",
        linewidth=0.8,
    )
    drawn |= _line(ax, run.x, run.get(f"eso_z2_{axis}_px_s"), "ESO z2", color="C5")
    _shade_probe(ax, run)
    _finish(ax, drawn, title, run.x_label, f"a{axis} (px/s)")


def _trajectory(ax: Panel, run: _Run, title: str) -> None:
    """Image-plane paths of the approach, x right and y up, start (o) and end (s)
    marked; the hand's path over a probe before it in grey."""
    sample = run.get("sample")
    approach = sample >= 0 if sample is not None else np.ones(run.n, dtype=bool)
    few = int(np.count_nonzero(approach)) <= _ANNOTATE_MAX_SAMPLES
    drawn = False
    probe_x, probe_y = run.get("hand_x_px"), run.get("hand_y_px")
    if probe_x is not None and probe_y is not None and not approach.all():
        px, py = probe_x[~approach], probe_y[~approach]
        thin = _thinned(px.shape[0])
        ax.plot(px[thin], py[thin], color="0.7", linewidth=0.6, label="probe")
    paths = (
        ("ref", "target p*", "C0", "x"),
        ("hand", "hand p", "C1", "o"),
        ("true_hand", "hand (true)", "C1", ""),
    )
    for prefix, label, color, marker in paths:
        x, y = run.get(f"{prefix}_x_px"), run.get(f"{prefix}_y_px")
        if x is None or y is None:
            continue
        x, y, numbers = x[approach], y[approach], run.x[approach]
        dashed = prefix.startswith("true")
        thin = _thinned(x.shape[0])  # (a path has no envelope; every k-th point of it)
        ax.plot(
            x[thin],
            y[thin],
            color=color,
            label=label,
            linewidth=0.6 if dashed else 1.0,
            linestyle="--" if dashed else "-",
            marker=marker if few else "",
            markersize=4,
            zorder=3 if prefix == "ref" else 2,  # the target stays visible over a noisy hand
        )
        ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
        if not ok.size:
            continue
        if not dashed:
            for end, shape in ((ok[0], "o"), (ok[-1], "s")):
                ax.plot(x[end : end + 1], y[end : end + 1], color=color, linestyle="",
                        marker=shape, markersize=8, filled=False, zorder=4)  # fmt: skip
        if few and prefix == "hand":
            for k in ok:
                ax.text(
                    float(x[k]),
                    float(y[k]),
                    str(int(numbers[k])) if run.x_label == "sample" else str(k),
                    fontsize=6,
                    offset_pt=(3.0, 3.0),
                )
        drawn = True
    ax.equal_aspect()
    _finish(ax, drawn, title + "  (o start, square end)", "x (px)", "y (px)")


def _timing(ax: Panel, run: _Run) -> bool:
    drawn = False
    for k, (name, label) in enumerate(
        (
            ("period_s", "period"),
            ("t_acquire_s", "acquire"),
            ("t_detect_s", "detect"),
            ("t_control_s", "control"),
            ("t_send_s", "send"),
        )
    ):
        values = run.get(name)
        drawn |= _line(ax, run.x, None if values is None else values * 1e3, label,
                       color=f"C{k}", linewidth=0.6)  # fmt: skip
    _shade_probe(ax, run)
    _finish(ax, drawn, "Loop period and stage durations", run.x_label, "ms")
    return drawn


_SIDES: Final = {"left": 0.07, "right": 0.98, "wspace": 0.22}
"""Every figure's side margins and the gap between its columns (figure fractions)."""


def _row(
    chart: Chart, cols: int, *, top: float, bottom: float, left: float = _SIDES["left"]
) -> list[Panel]:
    """A one-row figure's panels, with these margins (figure fractions)."""
    cells = chart.grid(1, cols, left=left, right=_SIDES["right"], bottom=bottom, top=top,
                       wspace=_SIDES["wspace"])  # fmt: skip
    return [chart.panel(*cell) for cell in cells[0]]


def _fig_axis(run: _Run, axis: str, number: int, dpi: int) -> Chart:
    """Fig. 2 (x) / Fig. 3 (y): (a) io, (b) control, (c) TD, (d) ESO z1 and z2."""
    chart = Chart(10, 7, dpi)
    cells = chart.grid(2, 2, left=_SIDES["left"], right=_SIDES["right"], wspace=_SIDES["wspace"],
                       bottom=0.07, top=0.91, hspace=0.32)  # fmt: skip
    _io(chart.panel(*cells[0][0]), run, axis, "(a) input, output, disturbance")
    _control(chart.panel(*cells[0][1]), run, axis, "(b) control")
    _td(chart.panel(*cells[1][0]), run, axis, "(c) TD output tracks input")
    left, bottom, right, top = cells[1][1]
    inner = chart.grid(2, 1, left=left, right=right, bottom=bottom, top=top, hspace=0.8)
    _eso_state(chart.panel(*inner[0][0]), run, axis, "(d) ESO estimates state")
    _eso_dist(chart.panel(*inner[1][0]), run, axis, "    and total disturbance")
    chart.title(f"Fig. {number}: system responses, {axis} direction", fontsize=10)
    return chart


def _fig_tracking(run: _Run, dpi: int) -> Chart:
    """Fig. 5: (a)/(c) io in x/y, (b)/(d) control in x/y, (e) image trajectory."""
    chart = Chart(10, 11, dpi)
    cells = chart.grid(3, 2, height_ratios=(1, 1, 1.6), left=_SIDES["left"],
                       right=_SIDES["right"], wspace=_SIDES["wspace"], bottom=0.05, top=0.94,
                       hspace=0.3)  # fmt: skip
    _io(chart.panel(*cells[0][0]), run, "x", "(a) x: input, output, disturbance")
    _control(chart.panel(*cells[0][1]), run, "x", "(b) x: control")
    _io(chart.panel(*cells[1][0]), run, "y", "(c) y: input, output, disturbance")
    _control(chart.panel(*cells[1][1]), run, "y", "(d) y: control")
    left, bottom, _, top = cells[2][0]
    _trajectory(chart.panel(left, bottom, cells[2][1][2], top), run,
                "(e) tracking trajectory in the image")  # fmt: skip
    chart.title("Fig. 5: tracking a moving target", fontsize=10)
    return chart


def _fig_pair(
    run: _Run, draw: Callable[[Panel, _Run, str, str], None], title: str, dpi: int
) -> Chart:
    chart = Chart(10, 4, dpi)
    x_panel, y_panel = _row(chart, 2, top=0.85, bottom=0.13)
    draw(x_panel, run, "x", "(a) x direction")
    draw(y_panel, run, "y", "(b) y direction")
    chart.title(title, fontsize=10)
    return chart


def _fig_trajectory(run: _Run, title: str, dpi: int) -> Chart:
    chart = Chart(7, 6, dpi)
    (panel,) = _row(chart, 1, top=0.94, bottom=0.09, left=0.1)
    _trajectory(panel, run, title)
    return chart


def _build(name: str, run: _Run, dpi: int) -> Chart:
    builders: dict[str, Callable[[], Chart]] = {
        "fig2_x": lambda: _fig_axis(run, "x", 2, dpi),
        "fig3_y": lambda: _fig_axis(run, "y", 3, dpi),
        "fig4_trajectory": lambda: _fig_trajectory(
            run, "Fig. 4: approaching trajectory to the static target", dpi
        ),
        "fig5_tracking": lambda: _fig_tracking(run, dpi),
        "fig6_input_output": lambda: _fig_pair(run, _io, "Fig. 6: system input and output", dpi),
        "fig7_control": lambda: _fig_pair(run, _control, "Fig. 7: control input", dpi),
        "fig8_trajectory": lambda: _fig_trajectory(
            run, "Fig. 8: tracking trajectory in the image", dpi
        ),
    }
    return builders[name]()


def write_figures(
    log_columns: Mapping[str, ArrayLike],
    out_dir: str | os.PathLike[str],
    kind: FigureKind,
    *,
    dpi: int = 100,
) -> list[Path]:
    """Write the PNG figures that suit ``kind`` into ``out_dir``; return their paths.

    Parameters
    ----------
    log_columns : ``{name: array of shape (n,)}`` as ``read_run_log`` returns.
    out_dir : folder for the PNGs (created if missing); existing files are replaced.
    kind : ``"static"``, ``"circle"`` or ``"experiment"`` (see the module docstring).
    dpi : resolution of the PNGs, dots per inch.
    """
    if kind not in FIGURE_KINDS:
        raise ConfigError(f"figure kind {kind!r}: must be one of {', '.join(FIGURE_KINDS)}")
    run = _Run(log_columns, by_sample=kind == "experiment")
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    charts = [(_build(name, run, dpi), folder / f"{name}.png") for name in FIGURE_KINDS[kind]]
    timing = Chart(10, 3.5, dpi)
    (panel,) = _row(timing, 1, top=0.9, bottom=0.15)
    if _timing(panel, run):
        charts.append((timing, folder / "timing.png"))
    # each PNG is encoded on a thread while the next figure is drawn (about 18 ms a figure)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="png") as writer:
        writes = [writer.submit(write_png, chart.render(), path) for chart, path in charts]
    for write in writes:
        write.result()  # (a failed write raises here)
    return [path for _, path in charts]


def write_probe_figure(
    log_columns: Mapping[str, ArrayLike],
    probe: Mapping[str, Any],
    out_dir: str | os.PathLike[str],
    *,
    dpi: int = 100,
) -> Path:
    """``probe.png``: the hand's measured image path over the probe's ticks (the first
    ``probe["ticks"]`` rows of the log), the response it measured as one arrow per
    probed robot axis (px for ``step_mm``), and what it chose (meta.json's ``probe``)."""
    ticks = int(probe["ticks"])
    x = np.asarray(log_columns["hand_x_px"], dtype=float)[:ticks]
    y = np.asarray(log_columns["hand_y_px"], dtype=float)[:ticks]
    chart = Chart(6, 5.5, dpi)
    (ax,) = _row(chart, 1, top=0.93, bottom=0.1, left=0.13)
    ax.plot(x, y, linestyle="", marker=".", markersize=3, color="0.5",
            label="hand seen during the probe")  # fmt: skip
    start = (float(np.nanmean(x[:4])), float(np.nanmean(y[:4])))
    response = np.asarray(probe["response_px_per_mm"], dtype=float)
    step_mm = float(probe.get("step_mm", 20.0))
    for k, axis in enumerate(probe["axes"]):
        dx, dy = response[0, k] * step_mm, response[1, k] * step_mm
        end = (start[0] + dx, start[1] + dy)
        ax.arrow(start, end, color=f"C{k}")
        ax.text(*end, f" robot {'xyz'[axis]} +{step_mm:g} mm", color=f"C{k}", fontsize=8)
    chose = " / ".join(probe.get("map", []))
    ax.title(f"probe: {ticks} ticks, noise {probe['noise_px']:.2f} px; chose {chose}", fontsize=9)
    ax.xlabel("image x (px)")
    ax.ylabel("image y (px)")
    ax.equal_aspect()
    ax.legend(loc="best", fontsize=8)
    return chart.save(Path(out_dir) / "probe.png")
