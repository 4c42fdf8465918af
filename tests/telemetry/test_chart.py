"""The PNG chart library: ticks, colours, lines and gaps, legends, log and equal axes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from hil_bench.telemetry.chart import Chart, _dashed, _tick_labels, nice_ticks, rgb

RED = (214, 39, 40)  # "C3"


def _reddish(pixels: np.ndarray) -> np.ndarray:
    return (pixels[..., 0] > 150) & (pixels[..., 1] < 120) & (pixels[..., 2] < 120)


@pytest.mark.parametrize(
    ("low", "high"), [(0.0, 12.3), (-0.13, 0.27), (195.0, 205.0), (1e-4, 9e-4), (-3e5, 7e5)]
)
def test_ticks_are_round_evenly_spaced_and_inside_the_range(low: float, high: float) -> None:
    ticks = nice_ticks(low, high, 6)
    assert 3 <= len(ticks) <= 12
    assert all(low - 1e-12 <= t <= high + 1e-12 for t in ticks)
    steps = np.diff(ticks)
    assert np.allclose(steps, steps[0])
    mantissa = steps[0] / 10 ** math.floor(math.log10(steps[0]))
    assert any(math.isclose(mantissa, m) for m in (1.0, 2.0, 2.5, 5.0))


def test_tick_labels_carry_the_decimals_their_step_needs() -> None:
    assert _tick_labels([0.0, 2.5, 5.0, 7.5]) == ["0.0", "2.5", "5.0", "7.5"]
    assert _tick_labels([0.0, 50.0, 100.0]) == ["0", "50", "100"]
    assert _tick_labels([-0.1, 0.0, 0.1]) == ["-0.1", "0.0", "0.1"]
    assert nice_ticks(1.0, 1.0) == [1.0]  # (a flat range: one tick, no division by zero)


def test_colours_are_read_as_matplotlib_names_them_and_bad_ones_are_refused() -> None:
    assert rgb("C0") == (31, 119, 180)
    assert rgb("C3") == RED
    assert rgb("0.5") == (128, 128, 128)
    assert rgb("k") == (0, 0, 0)
    assert rgb((1.0, 0.0, 0.0)) == (255, 0, 0)
    with pytest.raises(ValueError, match="'purple'"):
        rgb("purple")
    with pytest.raises(ValueError, match=r"0\.0-1\.0"):
        rgb("1.5")


def test_a_line_is_drawn_where_its_data_are_and_broken_at_a_nan(tmp_path: Path) -> None:
    chart = Chart(4, 3, dpi=100)
    panel = chart.panel(0.1, 0.1, 0.9, 0.9)
    x = np.linspace(0.0, 10.0, 201)
    y = np.full_like(x, 5.0)
    y[90:110] = np.nan  # a gap from x = 4.5 to 5.5
    panel.plot(x, y, color="C3", linewidth=2.0)
    panel.plot([0.0, 10.0], [0.0, 10.0], color="0.8")  # sets the y limits around 5
    path = chart.save(tmp_path / "line.png")
    image = np.asarray(Image.open(path).convert("RGB"))
    assert image.shape == (300, 400, 3)
    red_columns = np.flatnonzero(_reddish(image).any(axis=0))

    def column(x_data: float) -> float:  # (the limits are the data's with 5 % margins)
        return 40 + (x_data + 0.5) / 11.0 * 320

    assert abs(red_columns.min() - column(0.0)) < 3
    assert abs(red_columns.max() - column(10.0)) < 3
    gap = np.arange(round(column(4.6)), round(column(5.4)))  # inside the NaN stretch
    assert not np.isin(gap, red_columns).any()
    assert np.isin(np.arange(round(column(1.0)), round(column(4.0))), red_columns).all()
    rows = np.flatnonzero(_reddish(image).any(axis=1))
    assert abs(rows.mean() - 150) < 4  # y = 5 of 0-10: the middle of the panel
    assert (image[2, 2] == 255).all()  # the margin stays white


def test_the_same_chart_gives_the_same_bytes(tmp_path: Path) -> None:
    def draw(path: Path) -> bytes:
        chart = Chart(3, 2)
        panel = chart.panel(0.15, 0.15, 0.95, 0.85)
        panel.plot(np.arange(50), np.sin(np.arange(50) / 5), label="sin", linestyle="--")
        panel.fill_between(np.arange(50), -np.ones(50), np.ones(50), alpha=0.2)
        panel.legend()
        panel.title("t")
        panel.ylabel("y")
        return chart.save(path).read_bytes()

    assert draw(tmp_path / "a.png") == draw(tmp_path / "b.png")


def test_the_best_legend_place_covers_the_fewest_data_points() -> None:
    chart = Chart(4, 3)
    panel = chart.panel(0.1, 0.1, 0.9, 0.9)
    x = np.linspace(0.0, 1.0, 400)
    panel.plot(x, x**0.2, label="rises fast to the top right")  # fills the upper part
    panel._autoscale()
    points = panel._data_points()

    def covered(place: tuple[float, float]) -> int:
        x, y = place
        inside = (points[:, 0] >= x) & (points[:, 0] <= x + 200) & (points[:, 1] >= y)
        return int(np.count_nonzero(inside & (points[:, 1] <= y + 80)))

    assert covered(panel._legend_place("upper right", 200.0, 80.0)) > 0  # the first choice
    best = panel._legend_place("best", 200.0, 80.0)
    assert covered(best) == 0
    assert best != panel._legend_place("upper right", 200.0, 80.0)


def test_a_log_axis_has_decade_ticks_and_skips_values_that_are_not_positive() -> None:
    chart = Chart(4, 3)
    panel = chart.panel(0.15, 0.1, 0.9, 0.9)
    panel.plot([0.0, 1.0, 2.0, 3.0], [0.0, 0.05, 3.0, 200.0])
    panel.log_y()
    panel._autoscale()
    _, _, y0, y1 = panel._limits
    assert y0 < math.log10(0.05) < math.log10(200.0) < y1
    assert y0 > -3  # the zero was left out, not taken as log10(0)
    chart.render()  # draws without a warning or an error


def test_an_equal_aspect_panel_shows_one_unit_as_long_on_both_axes() -> None:
    chart = Chart(6, 3)
    panel = chart.panel(0.1, 0.1, 0.9, 0.9)
    panel.plot([0.0, 10.0], [0.0, 10.0])
    panel.equal_aspect()
    panel._autoscale()
    left, top, right, bottom = panel.box
    x0, x1, y0, y1 = panel._limits
    assert (x1 - x0) / (right - left) == pytest.approx((y1 - y0) / (bottom - top))
    assert x0 <= 0.0 <= 10.0 <= x1
    assert y0 <= 0.0 <= 10.0 <= y1


def test_a_dashed_line_is_on_for_its_pattern_share_of_its_length() -> None:
    points = np.column_stack([np.linspace(0.0, 1000.0, 7), np.zeros(7)])
    pieces = _dashed(points, [6.0, 4.0])
    drawn = sum(float(np.hypot(*np.diff(p, axis=0).T).sum()) for p in pieces)
    assert drawn == pytest.approx(600.0, abs=6.0)
    assert all(p[0, 0] <= p[-1, 0] for p in pieces)


def test_a_grid_of_panels_fills_its_margins_with_the_gaps_asked_for() -> None:
    chart = Chart(10, 7)
    cells = chart.grid(2, 2, left=0.1, right=0.9, bottom=0.1, top=0.9, wspace=0.25, hspace=0.5)
    (a, b), (c, _) = cells
    assert (a[0], b[2], a[3], c[1]) == pytest.approx((0.1, 0.9, 0.9, 0.1))  # the margins
    width = a[2] - a[0]
    assert b[0] - a[2] == pytest.approx(0.25 * width)
    height = a[3] - a[1]
    assert a[1] - c[3] == pytest.approx(0.5 * height)


def test_a_plot_of_unequal_lengths_or_an_unknown_style_is_refused() -> None:
    panel = Chart(2, 2).panel(0.1, 0.1, 0.9, 0.9)
    with pytest.raises(ValueError, match="x has 3 values, y 2"):
        panel.plot([1, 2, 3], [1, 2])
    with pytest.raises(ValueError, match="line style '~'"):
        panel.plot([1, 2], [1, 2], linestyle="~")


@pytest.mark.parametrize(
    ("low", "high", "target"),
    [(0.0102, 0.0132, 3), (1e6, 9e6, 3), (120_000.0, 130_000.0, 6), (1.99e7, 2.01e7, 6),
     (1e-4, 1.1e-4, 6), (199.999, 200.001, 6)],
)  # fmt: skip
def test_every_range_gets_two_ticks_or_more_and_no_two_share_a_label(
    low: float, high: float, target: int
) -> None:
    ticks = nice_ticks(low, high, target)
    labels = _tick_labels(ticks)
    assert len(ticks) >= 2
    assert len(set(labels)) == len(labels), labels
    assert all(math.isclose(float(label), tick, rel_tol=1e-6, abs_tol=1e-12)
               for label, tick in zip(labels, ticks, strict=True))  # fmt: skip


def test_a_translucent_line_is_as_light_where_it_folds_back_on_itself(tmp_path: Path) -> None:
    chart = Chart(3, 2, dpi=100)
    panel = chart.panel(0.1, 0.1, 0.9, 0.9)
    x = np.tile([0.0, 1.0], 500)  # a thousand segments over the same stretch
    panel.plot(x, np.full(1000, 0.5), color="k", alpha=0.6, linewidth=3.0)
    panel.plot([0.0, 1.0], [0.0, 1.0], color="w")  # the limits
    image = np.asarray(Image.open(chart.save(tmp_path / "a.png")).convert("L"))
    line = image[80:120, 60:240]  # (inside the frame, about the line's row)
    assert int(line.min()) < 200  # drawn
    assert int(line.min()) >= 90  # 255 * 0.4 = 102 (one layer), not ~0 (a thousand)


def test_a_band_is_broken_where_its_edges_are_missing(tmp_path: Path) -> None:
    chart = Chart(4, 2, dpi=100)
    panel = chart.panel(0.0, 0.0, 1.0, 1.0)
    x = np.arange(11.0)
    low, high = np.zeros(11), np.ones(11)
    low[4:7] = np.nan
    panel.fill_between(x, low, high, color="C3", alpha=1.0)
    image = np.asarray(Image.open(chart.save(tmp_path / "band.png")).convert("RGB"))
    columns = np.flatnonzero(_reddish(image).any(axis=0))
    gap = np.arange(round((5 + 0.5) / 11 * 400) - 5, round((5 + 0.5) / 11 * 400) + 5)
    assert columns.size
    assert not np.isin(gap, columns).any()  # x = 5: no band drawn across the gap


def test_a_png_is_written_whole_or_not_at_all(tmp_path: Path) -> None:
    from hil_bench.telemetry.chart import write_png

    path = tmp_path / "f.png"
    write_png(Image.new("RGB", (4, 4)), path)
    assert path.read_bytes()[:4] == b"\x89PNG"
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]  # no partial file left
    with pytest.raises(FileNotFoundError, match="missing"):
        write_png(Image.new("RGB", (4, 4)), tmp_path / "missing" / "f.png")
