"""Line charts as PNG, drawn with Pillow: the one drawing library of the bench's figures.

A :class:`Chart` is a canvas of ``width_in`` x ``height_in`` inches at ``dpi``; its
:class:`Panel` s are placed by figure fractions, as matplotlib's ``subplots_adjust``
places axes. A panel keeps what is drawn on it and lays it out when the chart is
saved: limits from the data with 5 % margins, "nice" ticks (1, 2, 2.5 or 5 times a
power of ten), a grid, a legend placed where it covers the fewest data points.

Why not matplotlib: importing it took 0.45 s here and drawing a ``paper-static``
run's five figures 1.1-1.2 s, in a command whose run takes 0.5 s (docs/dependencies.md).
Here a figure takes about 40 ms. Sizes are in points (1/72 in) as in matplotlib; the
canvas is drawn at twice its size and reduced, which smooths lines and text.

Colours: ``"C0"``-``"C9"`` (matplotlib's tab10 cycle), ``"k"``, ``"w"``, a grey level
``"0.0"``-``"1.0"``, ``"#rrggbb"`` or an RGB tuple. Line styles: ``"-"``, ``"--"``,
``":"``, ``"-."``. Markers: ``"o"``, ``"s"``, ``"x"``, ``"."``, ``"^"``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike
from PIL import Image, ImageDraw, ImageFont

from hil_bench.types import FloatArray

__all__ = ["Chart", "Panel", "nice_ticks", "rgb", "write_png"]

RGB = tuple[int, int, int]
Coords = Literal["data", "axes"]
Loc = Literal[
    "best", "upper right", "upper left", "lower left", "lower right", "right",
    "center left", "center right", "lower center", "upper center", "center",
]  # fmt: skip

_TAB10: Final = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf",
)  # fmt: skip
_SUPERSAMPLE: Final = 2
_MARGIN: Final = 0.05  # of the data range, on each side (matplotlib's default)
_DASHES: Final = {"-": (), "--": (3.7, 1.6), ":": (1.0, 1.65), "-.": (6.4, 1.6, 1.0, 1.6)}
_LEGEND_ORDER: Final[tuple[Loc, ...]] = (
    "upper right", "upper left", "lower left", "lower right", "right",
    "center left", "center right", "lower center", "upper center", "center",
)  # fmt: skip
_MAX_DASHES: Final = 3000  # a line's dashes at most, each drawn on its own
_TICK_LENGTH_PT: Final = 3.5


def rgb(color: str | Sequence[float]) -> RGB:
    """A colour spec (module docstring) as 8-bit RGB."""
    if not isinstance(color, str):
        r, g, b = (float(c) for c in color[:3])
        scale = 255.0 if max(r, g, b) <= 1.0 else 1.0
        return (round(r * scale), round(g * scale), round(b * scale))
    if len(color) == 2 and color[0] == "C" and color[1].isdigit():
        color = _TAB10[int(color[1])]
    if color in ("k", "black"):
        return (0, 0, 0)
    if color in ("w", "white"):
        return (255, 255, 255)
    if color.startswith("#") and len(color) == 7:
        return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))
    try:
        grey = float(color)
    except ValueError:
        raise ValueError(f"colour {color!r}: not a colour this chart knows") from None
    if not 0.0 <= grey <= 1.0:
        raise ValueError(f"colour {color!r}: a grey level is 0.0-1.0")
    level = round(grey * 255)
    return (level, level, level)


def nice_ticks(low: float, high: float, target: int = 6) -> list[float]:
    """About ``target`` evenly spaced round values within ``[low, high]``, at least two
    where the range is not flat: a step of 1, 2, 2.5 or 5 times a power of ten."""
    span = high - low
    if not (math.isfinite(low) and math.isfinite(high) and math.isfinite(span)) or span <= 0:
        return [low] if math.isfinite(low) else []
    raw = span / max(target, 2)
    if raw <= 0.0 or not math.isfinite(math.log10(raw)):
        return [low, high]
    power = 10.0 ** math.floor(math.log10(raw))
    steps = [m * power for m in (10.0, 5.0, 2.5, 2.0, 1.0, 0.5, 0.25, 0.2, 0.1)]
    # the smallest round step not below the raw one; smaller ones until two ticks fit
    start = max(k for k, step in enumerate(steps) if step >= raw * 0.999)
    ticks: list[float] = []
    for step in steps[start:]:
        first = math.ceil(low / step - 1e-9)
        ticks = [k * step for k in range(first, math.floor(high / step + 1e-9) + 1)]
        if len(ticks) >= 2:
            break
    return ticks


def _tick_labels(ticks: Sequence[float]) -> list[str]:
    """Labels that tell every tick apart, with one format for all of them: fixed
    decimals, or significant digits in ``e`` notation above 1e5 or below 1e-3."""
    if not ticks:
        return []
    big = max(abs(t) for t in ticks)
    step = abs(ticks[1] - ticks[0]) if len(ticks) > 1 else abs(ticks[0]) or 1.0
    scientific = big >= 1e5 or 0 < big < 1e-3
    if scientific:
        digits = max(1, math.floor(math.log10(big)) - math.floor(math.log10(step) + 1e-9) + 1)
        if not math.isclose(float(f"{step:.{digits}g}"), step, rel_tol=1e-6):
            digits += 1  # (2.5 x 10^k: one digit more)
        return [f"{t:.{digits - 1}e}" if t else "0" for t in ticks]
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    if not math.isclose(round(step, decimals), step, rel_tol=1e-6):
        decimals += 1  # (2.5 x 10^k: one decimal more than its power)
    return [f"{t + 0.0:.{decimals}f}" for t in ticks]


@lru_cache(maxsize=32)
def _font(size_px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size_px)


@dataclass(eq=False)
class _Line:
    x: FloatArray
    y: FloatArray
    color: RGB
    alpha: float
    width_pt: float
    style: str
    marker: str
    marker_pt: float
    filled: bool
    label: str | None
    zorder: float


@dataclass(eq=False)
class _Fill:
    x: FloatArray
    low: FloatArray
    high: FloatArray
    color: RGB
    alpha: float
    label: str | None


@dataclass(eq=False)
class _Span:
    x0: float
    x1: float
    color: RGB
    label: str | None


@dataclass(eq=False)
class _VLine:
    x: float
    color: RGB
    width_pt: float
    style: str


@dataclass(eq=False)
class _Text:
    x: float
    y: float
    text: str
    x_in: Coords
    y_in: Coords
    ha: str
    va: str
    size_pt: float
    color: RGB
    offset_pt: tuple[float, float]


@dataclass(eq=False)
class _Arrow:
    start: tuple[float, float]
    end: tuple[float, float]
    color: RGB


@dataclass(eq=False)
class _Legend:
    loc: Loc
    size_pt: float
    ncol: int


@dataclass(eq=False)
class Panel:
    """One set of axes on a :class:`Chart`: what is drawn on it, laid out at save."""

    chart: Chart
    box: tuple[float, float, float, float]  # (left, top, right, bottom), canvas px
    _lines: list[_Line] = field(default_factory=list)
    _fills: list[_Fill] = field(default_factory=list)
    _spans: list[_Span] = field(default_factory=list)
    _vlines: list[_VLine] = field(default_factory=list)
    _texts: list[_Text] = field(default_factory=list)
    _arrows: list[_Arrow] = field(default_factory=list)
    _title: tuple[str, float] | None = None
    _xlabel: tuple[str, float] | None = None
    _ylabel: tuple[str, float] | None = None
    _grid: bool = False
    _legend: _Legend | None = None
    _log_y: bool = False
    _equal: bool = False
    _limits: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)

    # -- what is drawn -------------------------------------------------------------

    def plot(
        self,
        x: ArrayLike,
        y: ArrayLike,
        *,
        color: str | Sequence[float] = "C0",
        linewidth: float = 1.0,
        linestyle: str = "-",
        marker: str = "",
        markersize: float = 4.0,
        filled: bool = True,
        label: str | None = None,
        alpha: float = 1.0,
        zorder: float = 2.0,
    ) -> None:
        """A line through ``(x, y)`` (shape ``(n,)`` each; a NaN breaks it), with
        ``linestyle`` ``""`` for markers alone. Sizes in points."""
        if linestyle not in (*_DASHES, ""):
            raise ValueError(f"line style {linestyle!r}: one of {', '.join(_DASHES)} or ''")
        xs = np.asarray(x, dtype=np.float64).reshape(-1)
        ys = np.asarray(y, dtype=np.float64).reshape(-1)
        if xs.shape != ys.shape:
            raise ValueError(f"plot: x has {xs.shape[0]} values, y {ys.shape[0]}")
        self._lines.append(
            _Line(
                xs,
                ys,
                rgb(color),
                alpha,
                linewidth,
                linestyle,
                marker,
                markersize,
                filled,
                label,
                zorder,
            )
        )

    def fill_between(
        self,
        x: ArrayLike,
        low: ArrayLike,
        high: ArrayLike,
        *,
        color: str | Sequence[float] = "C0",
        alpha: float = 0.2,
        label: str | None = None,
    ) -> None:
        """The band between ``low`` and ``high`` over ``x`` (shape ``(n,)`` each; a NaN
        breaks it)."""
        xs, lows, highs = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (x, low, high))
        if not xs.shape == lows.shape == highs.shape:
            raise ValueError(
                f"fill_between: x, low and high have {xs.shape[0]}, {lows.shape[0]} and "
                f"{highs.shape[0]} values"
            )
        self._fills.append(_Fill(xs, lows, highs, rgb(color), alpha, label))

    def stairs(
        self, counts: ArrayLike, edges: ArrayLike, *, color: str = "C0", alpha: float = 0.6
    ) -> None:
        """A filled histogram: ``counts`` (shape ``(n,)``) between ``edges`` (``(n+1,)``)."""
        c = np.asarray(counts, dtype=np.float64).reshape(-1)
        e = np.asarray(edges, dtype=np.float64).reshape(-1)
        if e.shape[0] != c.shape[0] + 1:
            raise ValueError(f"stairs: {c.shape[0]} counts need {c.shape[0] + 1} edges")
        x = np.repeat(e, 2)[1:-1]
        y = np.repeat(c, 2)
        self.fill_between(x, np.zeros_like(y), y, color=color, alpha=alpha)

    def axvspan(
        self, x0: float, x1: float, *, color: str = "0.9", label: str | None = None
    ) -> None:
        """A shaded stretch of the x axis, the panel's full height."""
        self._spans.append(_Span(float(x0), float(x1), rgb(color), label))

    def axvline(
        self, x: float, *, color: str = "C0", linestyle: str = "--", linewidth: float = 1.0
    ) -> None:
        """A vertical line at ``x``, the panel's full height."""
        if linestyle not in _DASHES:
            raise ValueError(f"line style {linestyle!r}: one of {', '.join(_DASHES)}")
        self._vlines.append(_VLine(float(x), rgb(color), linewidth, linestyle))

    def text(
        self,
        x: float,
        y: float,
        text: str,
        *,
        x_in: Coords = "data",
        y_in: Coords = "data",
        ha: Literal["left", "center", "right"] = "left",
        va: Literal["top", "center", "bottom", "baseline"] = "baseline",
        fontsize: float = 8.0,
        color: str | Sequence[float] = "k",
        offset_pt: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        """``text`` at ``(x, y)``, each in data units or as a fraction of the panel
        (``"axes"``), moved by ``offset_pt`` (right, up)."""
        self._texts.append(
            _Text(float(x), float(y), text, x_in, y_in, ha, va, fontsize, rgb(color), offset_pt)
        )

    def arrow(
        self, start: tuple[float, float], end: tuple[float, float], *, color: str = "C0"
    ) -> None:
        """An arrow from ``start`` to ``end`` (data units), its head at ``end``."""
        self._arrows.append(
            _Arrow((float(start[0]), float(start[1])), (float(end[0]), float(end[1])), rgb(color))
        )

    def title(self, text: str, fontsize: float = 9.0) -> None:
        self._title = (text, fontsize)

    def xlabel(self, text: str, fontsize: float = 8.0) -> None:
        self._xlabel = (text, fontsize)

    def ylabel(self, text: str, fontsize: float = 8.0) -> None:
        self._ylabel = (text, fontsize)

    def grid(self, on: bool = True) -> None:
        self._grid = on

    def legend(self, loc: Loc = "best", fontsize: float = 7.0, ncol: int = 1) -> None:
        """A legend of the labelled lines, bands and spans, at ``loc`` (``"best"``: the
        place that covers the fewest data points)."""
        self._legend = _Legend(loc, fontsize, max(1, ncol))

    def log_y(self) -> None:
        """A logarithmic y axis (values <= 0 are not drawn)."""
        self._log_y = True

    def equal_aspect(self) -> None:
        """One data unit as long on x as on y (the limits widen to fit)."""
        self._equal = True

    # -- layout ------------------------------------------------------------------

    def _ys(self, y: FloatArray) -> FloatArray:
        if not self._log_y:
            return y
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(y > 0, np.log10(y), np.nan)

    def _autoscale(self) -> None:
        xs: list[FloatArray] = []
        ys: list[FloatArray] = []
        for line in self._lines:
            xs.append(line.x)
            ys.append(self._ys(line.y))
        for fill in self._fills:
            xs.append(fill.x)
            ys.extend((self._ys(fill.low), self._ys(fill.high)))
        for span in self._spans:
            xs.append(np.array([span.x0, span.x1]))
        for vline in self._vlines:
            xs.append(np.array([vline.x]))
        for arrow in self._arrows:
            xs.append(np.array([arrow.start[0], arrow.end[0]]))
            ys.append(self._ys(np.array([arrow.start[1], arrow.end[1]])))
        x0, x1 = _range(xs)
        y0, y1 = _range(ys)
        if self._equal:
            left, top, right, bottom = self.box
            per_px = max((x1 - x0) / (right - left), (y1 - y0) / (bottom - top))
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            half_x, half_y = per_px * (right - left) / 2, per_px * (bottom - top) / 2
            x0, x1, y0, y1 = cx - half_x, cx + half_x, cy - half_y, cy + half_y
        self._limits = (x0, x1, y0, y1)

    def _px(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Data (y already on its scale) to canvas pixels."""
        left, top, right, bottom = self.box
        x0, x1, y0, y1 = self._limits
        return (
            left + (x - x0) * ((right - left) / (x1 - x0)),
            bottom - (y - y0) * ((bottom - top) / (y1 - y0)),
        )

    def _draw(self, draw: ImageDraw.ImageDraw) -> None:
        self._autoscale()
        chart = self.chart
        left, top, right, bottom = self.box
        x0, x1, y0, y1 = self._limits
        x_ticks = nice_ticks(x0, x1, max(3, min(9, round((right - left) / chart.px(60)))))
        if self._log_y:
            every = max(1, math.ceil((math.floor(y1) - math.ceil(y0) + 1) / 8))  # (<= 8)
            y_ticks = [float(k) for k in range(math.ceil(y0), math.floor(y1) + 1, every)]
            if len(y_ticks) < 2:
                y_ticks = [math.log10(v) for v in nice_ticks(10**y0, 10**y1, 4) if v > 0]
            y_labels = [f"{10**t:g}" for t in y_ticks]
        else:
            y_ticks = nice_ticks(y0, y1, max(3, min(8, round((bottom - top) / chart.px(32)))))
            y_labels = _tick_labels(y_ticks)
        tx, _ = self._px(np.array(x_ticks), np.zeros(len(x_ticks)))
        _, ty = self._px(np.zeros(len(y_ticks)), np.array(y_ticks))
        for span in self._spans:
            sx, _ = self._px(np.array([span.x0, span.x1]), np.zeros(2))
            draw.rectangle((float(sx[0]), top, float(sx[1]), bottom), fill=span.color)
        if self._grid:
            grid = (222, 222, 222)
            for gx in tx:
                draw.line((float(gx), top, float(gx), bottom), fill=grid, width=chart.width(0.4))
            for gy in ty:
                draw.line((left, float(gy), right, float(gy)), fill=grid, width=chart.width(0.4))
        for fill in self._fills:
            self._draw_fill(draw, fill)
        for vline in self._vlines:
            vx, _ = self._px(np.array([vline.x]), np.zeros(1))
            pts = np.array([[vx[0], top], [vx[0], bottom]])
            chart.polyline(draw, pts, vline.color, 1.0, vline.width_pt, vline.style)
        for line in sorted(self._lines, key=lambda item: item.zorder):
            self._draw_line(draw, line)
        for arrow in self._arrows:
            self._draw_arrow(draw, arrow)
        # frame, ticks, labels
        draw.rectangle((left, top, right, bottom), outline=(0, 0, 0), width=chart.width(0.8))
        tick = chart.px(_TICK_LENGTH_PT)
        font = chart.font(chart.tick_pt)
        for gx, label in zip(tx, _tick_labels(x_ticks), strict=True):
            draw.line(
                (float(gx), bottom, float(gx), bottom + tick),
                fill=(0, 0, 0),
                width=chart.width(0.8),
            )
            draw.text(
                (float(gx), bottom + tick * 1.4), label, font=font, fill=(0, 0, 0), anchor="ma"
            )
        widest = 0.0
        for gy, label in zip(ty, y_labels, strict=True):
            draw.line(
                (left - tick, float(gy), left, float(gy)), fill=(0, 0, 0), width=chart.width(0.8)
            )
            draw.text((left - tick * 1.4, float(gy)), label, font=font, fill=(0, 0, 0), anchor="rm")
            widest = max(widest, draw.textlength(label, font=font))
        if self._title:
            text, size = self._title
            draw.text(
                ((left + right) / 2, top - chart.px(4)),
                text,
                font=chart.font(size),
                fill=(0, 0, 0),
                anchor="md",
            )
        if self._xlabel:
            text, size = self._xlabel
            y = bottom + tick * 1.4 + chart.px(chart.tick_pt) * 1.25
            draw.text(
                ((left + right) / 2, y), text, font=chart.font(size), fill=(0, 0, 0), anchor="ma"
            )
        if self._ylabel:
            text, size = self._ylabel
            x = left - tick * 1.4 - widest - chart.px(3)
            chart.vertical_text((x, (top + bottom) / 2), text, size)
        for item in self._texts:
            self._draw_text(draw, item)
        if self._legend is not None:
            self._draw_legend(draw, self._legend)

    def _draw_line(self, draw: ImageDraw.ImageDraw, line: _Line) -> None:
        px, py = self._px(line.x, self._ys(line.y))
        pts = np.column_stack([px, py])
        if line.style:
            self.chart.polyline(draw, pts, line.color, line.alpha, line.width_pt, line.style)
        if line.marker:
            self.chart.markers(draw, pts, line.marker, line.marker_pt, line.color, line.filled)

    def _draw_fill(self, draw: ImageDraw.ImageDraw, fill: _Fill) -> None:
        """The band, one polygon for each stretch between non-finite samples."""
        low, high = self._ys(fill.low), self._ys(fill.high)
        xs, lo_px = self._px(fill.x, low)
        _, hi_px = self._px(fill.x, high)
        color = (*fill.color, round(255 * fill.alpha))
        for run in _finite_runs(np.column_stack([xs, hi_px, lo_px])):
            if run.shape[0] < 2:
                continue
            ring = np.concatenate([run[:, [0, 1]], run[::-1][:, [0, 2]]])
            draw.polygon(ring.ravel().tolist(), fill=color)

    def _draw_arrow(self, draw: ImageDraw.ImageDraw, arrow: _Arrow) -> None:
        sx, sy = self._px(
            np.array([arrow.start[0], arrow.end[0]]),
            self._ys(np.array([arrow.start[1], arrow.end[1]])),
        )
        if not np.isfinite([*sx, *sy]).all():
            return
        width = self.chart.width(1.0)
        draw.line(
            (float(sx[0]), float(sy[0]), float(sx[1]), float(sy[1])), fill=arrow.color, width=width
        )
        angle = math.atan2(sy[1] - sy[0], sx[1] - sx[0])
        head = self.chart.px(6)
        for side in (-0.45, 0.45):
            hx = sx[1] - head * math.cos(angle + side)
            hy = sy[1] - head * math.sin(angle + side)
            draw.line(
                (float(sx[1]), float(sy[1]), float(hx), float(hy)), fill=arrow.color, width=width
            )

    def _draw_text(self, draw: ImageDraw.ImageDraw, item: _Text) -> None:
        left, top, right, bottom = self.box
        px, py = self._px(np.array([item.x]), self._ys(np.array([item.y])))
        x = left + item.x * (right - left) if item.x_in == "axes" else float(px[0])
        y = bottom - item.y * (bottom - top) if item.y_in == "axes" else float(py[0])
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        x += self.chart.px(item.offset_pt[0])
        y -= self.chart.px(item.offset_pt[1])
        anchor = {"left": "l", "center": "m", "right": "r"}[item.ha] + {
            "top": "a",
            "center": "m",
            "bottom": "d",
            "baseline": "s",
        }[item.va]
        draw.text(
            (x, y), item.text, font=self.chart.font(item.size_pt), fill=item.color, anchor=anchor
        )

    def _entries(self) -> list[tuple[str, _Line | _Fill | _Span]]:
        items: list[_Line | _Fill | _Span] = [*self._lines, *self._fills, *self._spans]
        return [(item.label, item) for item in items if item.label]  # (matplotlib's order)

    def _draw_legend(self, draw: ImageDraw.ImageDraw, legend: _Legend) -> None:
        entries = self._entries()
        if not entries:
            return
        chart = self.chart
        font = chart.font(legend.size_pt)
        row_h = chart.px(legend.size_pt * 1.45)
        sample_w = chart.px(legend.size_pt * 2.6)
        gap = chart.px(legend.size_pt * 0.6)
        rows = math.ceil(len(entries) / legend.ncol)
        widths = [0.0] * legend.ncol
        for k, (label, _) in enumerate(entries):
            col = k // rows
            widths[col] = max(widths[col], sample_w + gap + draw.textlength(label, font=font))
        pad = chart.px(4)
        box_w = sum(widths) + gap * (legend.ncol - 1) + 2 * pad
        box_h = rows * row_h + 2 * pad
        x, y = self._legend_place(legend.loc, box_w, box_h)
        draw.rectangle(
            (x, y, x + box_w, y + box_h),
            fill=(255, 255, 255, 215),
            outline=(205, 205, 205),
            width=chart.width(0.8),
        )
        for k, (label, item) in enumerate(entries):
            col, row = divmod(k, rows)
            ex = x + pad + sum(widths[:col]) + gap * col
            ey = y + pad + (row + 0.5) * row_h
            if isinstance(item, _Line):
                pts = np.array([[ex, ey], [ex + sample_w, ey]])
                if item.style:
                    chart.polyline(draw, pts, item.color, item.alpha, item.width_pt, item.style)
                if item.marker:
                    chart.markers(
                        draw,
                        pts[:1] + np.array([[sample_w / 2, 0.0]]),
                        item.marker,
                        item.marker_pt,
                        item.color,
                        item.filled,
                    )
            else:
                alpha = item.alpha if isinstance(item, _Fill) else 1.0
                draw.rectangle(
                    (ex, ey - row_h * 0.3, ex + sample_w, ey + row_h * 0.3),
                    fill=(*item.color, round(255 * alpha)),
                )
            draw.text((ex + sample_w + gap, ey), label, font=font, fill=(0, 0, 0), anchor="lm")

    def _legend_place(self, loc: Loc, width: float, height: float) -> tuple[float, float]:
        left, top, right, bottom = self.box
        inset = self.chart.px(5)

        def corner(where: Loc) -> tuple[float, float]:
            vertical, _, horizontal = where.partition(" ")
            if where in ("right", "center"):
                vertical, horizontal = "center", where
            x = {
                "left": left + inset,
                "right": right - inset - width,
                "center": (left + right - width) / 2,
            }[horizontal or "center"]
            y = {
                "upper": top + inset,
                "lower": bottom - inset - height,
                "center": (top + bottom - height) / 2,
            }[vertical]
            return x, y

        if loc != "best":
            return corner(loc)
        points = self._data_points()

        def covered(place: tuple[float, float]) -> int:
            x, y = place
            inside = (points[:, 0] >= x) & (points[:, 0] <= x + width)
            return int(
                np.count_nonzero(inside & (points[:, 1] >= y) & (points[:, 1] <= y + height))
            )

        return min((corner(where) for where in _LEGEND_ORDER), key=covered)  # (the first least)

    def _data_points(self) -> FloatArray:
        """Canvas points of the lines and bands (at most 2000 a series; a series of few
        points is filled in along its segments, so a legend does not sit on a line)."""
        parts = []
        series = [(line.x, line.y) for line in self._lines]
        series += [(fill.x, edge) for fill in self._fills for edge in (fill.low, fill.high)]
        for x, y in series:
            n = x.shape[0]
            if 1 < n < 200:
                k = np.linspace(0.0, n - 1.0, 20 * (n - 1) + 1)
                x, y = np.interp(k, np.arange(n), x), np.interp(k, np.arange(n), y)
            step = max(1, x.shape[0] // 2000)
            parts.append(np.column_stack(self._px(x[::step], self._ys(y[::step]))))
        if not parts:
            return np.zeros((0, 2))
        points = np.concatenate(parts)
        return points[np.isfinite(points).all(axis=1)]


def _range(parts: list[FloatArray]) -> tuple[float, float]:
    """The finite span of ``parts`` with :data:`_MARGIN` each side; (0, 1) if none."""
    finite = [p[np.isfinite(p)] for p in parts]
    finite = [p for p in finite if p.size]
    if not finite:
        return 0.0, 1.0
    low = min(float(p.min()) for p in finite)
    high = max(float(p.max()) for p in finite)
    if high == low:
        pad = abs(low) * 0.05 or 0.5
        return low - pad, high + pad
    pad = (high - low) * _MARGIN
    return low - pad, high + pad


class Chart:
    """A canvas of ``width_in`` x ``height_in`` inches at ``dpi``, saved as one PNG."""

    def __init__(
        self, width_in: float, height_in: float, dpi: int = 100, *, tick_fontsize: float = 7.0
    ) -> None:
        self.dpi = dpi
        self.tick_pt = tick_fontsize
        self._scale = dpi / 72.0 * _SUPERSAMPLE  # canvas px per point
        self.size_px = (round(width_in * dpi), round(height_in * dpi))
        self._canvas = (self.size_px[0] * _SUPERSAMPLE, self.size_px[1] * _SUPERSAMPLE)
        self.panels: list[Panel] = []
        self._title: tuple[str, float] | None = None
        self._image: Image.Image | None = None  # (while rendering)

    # -- units -------------------------------------------------------------------

    def px(self, points: float) -> float:
        """Points to canvas pixels."""
        return points * self._scale

    def width(self, points: float) -> int:
        """A line width in points as whole canvas pixels (at least 1)."""
        return max(1, round(points * self._scale))

    def font(self, size_pt: float) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
        return _font(max(1, round(self.px(size_pt))))

    # -- layout ------------------------------------------------------------------

    def panel(self, left: float, bottom: float, right: float, top: float) -> Panel:
        """A panel whose frame spans these figure fractions (0 at the left and bottom)."""
        w, h = self._canvas
        box = (left * w, (1.0 - top) * h, right * w, (1.0 - bottom) * h)
        panel = Panel(self, box)
        self.panels.append(panel)
        return panel

    def grid(
        self,
        rows: int,
        cols: int,
        *,
        left: float,
        right: float,
        bottom: float,
        top: float,
        wspace: float = 0.2,
        hspace: float = 0.2,
        height_ratios: Sequence[float] | None = None,
    ) -> list[list[tuple[float, float, float, float]]]:
        """The ``(left, bottom, right, top)`` figure fractions of a ``rows`` x ``cols``
        grid's cells, row by row from the top; ``wspace`` / ``hspace`` are the gaps as
        fractions of a mean cell's width / height, as in matplotlib."""
        ratios = list(height_ratios or [1.0] * rows)
        if len(ratios) != rows:
            raise ValueError(f"grid: {len(ratios)} height ratios for {rows} rows")
        cell_w = (right - left) / (cols + wspace * (cols - 1))
        mean_h = (top - bottom) / (rows + hspace * (rows - 1))
        heights = [mean_h * rows * r / sum(ratios) for r in ratios]
        cells = []
        y_top = top
        for r in range(rows):
            row = []
            for c in range(cols):
                x_left = left + c * cell_w * (1 + wspace)
                row.append((x_left, y_top - heights[r], x_left + cell_w, y_top))
            cells.append(row)
            y_top -= heights[r] + hspace * mean_h
        return cells

    def title(self, text: str, fontsize: float = 10.0) -> None:
        self._title = (text, fontsize)

    # -- drawing -----------------------------------------------------------------

    def polyline(
        self,
        draw: ImageDraw.ImageDraw,
        points: FloatArray,
        color: RGB,
        alpha: float,
        width_pt: float,
        style: str,
    ) -> None:
        """``points`` (canvas px, shape ``(n, 2)``) joined, broken at non-finite ones. A
        translucent line is drawn opaque on a mask and laid on once, so its segments'
        overlaps do not darken it."""
        width = self.width(width_pt)
        pattern = [self.px(max(p * width_pt, 0.9)) for p in _DASHES[style]]
        runs = [run for run in _finite_runs(points) if run.shape[0] >= 2]
        if not runs:
            return
        target, origin = draw, np.zeros(2)
        fill: int | RGB = color
        mask: Image.Image | None = None
        if alpha < 1.0:
            ends = np.concatenate(runs)
            low = np.floor(ends.min(axis=0)) - width
            high = np.ceil(ends.max(axis=0)) + width
            mask = Image.new("L", (int(high[0] - low[0]) + 1, int(high[1] - low[1]) + 1), 0)
            target, fill, origin = ImageDraw.Draw(mask), 255, low
        for run in runs:
            for piece in _dashed(run, pattern) if pattern else [run]:
                if piece.shape[0] >= 2:
                    target.line(
                        (piece - origin).ravel().tolist(),
                        fill=fill,
                        width=width,
                        joint="curve" if width > 2 else None,
                    )
        if mask is not None:
            mask = mask.point(lambda level: round(level * alpha))
            self._rendering().paste(color, (int(origin[0]), int(origin[1])), mask)

    def markers(
        self,
        draw: ImageDraw.ImageDraw,
        points: FloatArray,
        marker: str,
        size_pt: float,
        color: RGB,
        filled: bool,
    ) -> None:
        """One ``marker`` at each finite point (canvas px, shape ``(n, 2)``)."""
        r = self.px(size_pt) / 2
        if marker == ".":
            r, marker = max(r * 0.5, self.px(1.0)), "o"
        width = self.width(1.0)
        ok = points[np.isfinite(points).all(axis=1)]
        for x, y in ok.tolist():
            box = (x - r, y - r, x + r, y + r)
            if marker == "o":
                draw.ellipse(box, fill=color if filled else None, outline=color, width=width)
            elif marker == "s":
                draw.rectangle(box, fill=color if filled else None, outline=color, width=width)
            elif marker == "^":
                tri = [(x, y - r), (x + r, y + r), (x - r, y + r)]
                draw.polygon(tri, fill=color if filled else None, outline=color)
            elif marker == "x":
                draw.line((x - r, y - r, x + r, y + r), fill=color, width=width)
                draw.line((x - r, y + r, x + r, y - r), fill=color, width=width)
            else:
                raise ValueError(f"marker {marker!r}: one of o s x . ^")

    def vertical_text(self, anchor: tuple[float, float], text: str, size_pt: float) -> None:
        """``text`` read bottom to top, its right edge at ``anchor[0]`` and its middle at
        ``anchor[1]`` (canvas px)."""
        font = self.font(size_pt)
        left, top, right, bottom = font.getbbox(text)
        mask = Image.new("L", (int(right - left) + 2, int(bottom - top) + 2), 0)
        ImageDraw.Draw(mask).text((-left + 1, -top + 1), text, font=font, fill=255)
        mask = mask.rotate(90, expand=True)
        x = round(anchor[0] - mask.width)
        y = round(anchor[1] - mask.height / 2)
        self._rendering().paste((0, 0, 0), (x, y), mask)

    def _rendering(self) -> Image.Image:
        """The canvas being drawn (only inside :meth:`render`)."""
        if self._image is None:
            raise RuntimeError("a chart draws onto its canvas only while it renders")
        return self._image

    def render(self) -> Image.Image:
        """Lay out and draw every panel: the finished RGB image, ``size_px`` large."""
        image = Image.new("RGB", self._canvas, (255, 255, 255))
        draw = ImageDraw.Draw(image, "RGBA")
        self._image = image
        try:
            for panel in self.panels:
                panel._draw(draw)
        finally:
            self._image = None
        if self._title:
            text, size = self._title
            draw.text(
                (self._canvas[0] / 2, self.px(6)),
                text,
                font=self.font(size),
                fill=(0, 0, 0),
                anchor="ma",
            )
        return image.reduce(_SUPERSAMPLE)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Draw the chart and write it as a PNG at ``path``."""
        out = Path(path)
        write_png(self.render(), out)
        return out


def write_png(image: Image.Image, path: Path) -> None:
    """``image`` as a PNG at ``path``, whole or not at all (written beside it, then
    renamed). Pillow's encoder lets go of the GIL, so a caller may draw the next chart
    while a thread writes this one; zlib level 6 took 18 ms for a 1000 x 700 figure
    here, level 1 15 ms for 14 % more bytes."""
    partial = path.with_name(path.name + ".partial")
    try:
        image.save(partial, format="PNG", compress_level=6)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def _finite_runs(points: FloatArray) -> list[FloatArray]:
    """The stretches of ``points`` (shape ``(n, k)``) between rows with a non-finite value."""
    ok = np.isfinite(points).all(axis=1)
    if ok.all():
        return [points]
    edges = np.flatnonzero(np.diff(np.concatenate([[False], ok, [False]]).astype(np.int8)))
    return [points[a:b] for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _dashed(points: FloatArray, pattern: Sequence[float]) -> list[FloatArray]:
    """``points`` (shape ``(n, 2)``) cut into the "on" pieces of a dash ``pattern``
    (on, off, ... lengths in the points' own units)."""
    steps = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    total = float(s[-1])
    period = float(sum(pattern))
    if total <= 0.0 or period <= 0.0:
        return [points]
    if total / period > _MAX_DASHES:  # (a long noisy path: longer dashes, not 10^5 of them)
        pattern = [p * total / period / _MAX_DASHES for p in pattern]
        period = float(sum(pattern))
    offsets = np.cumsum([0.0, *pattern[:-1]])[::2]  # where each "on" starts in a period
    begins = np.arange(0.0, total, period)[:, None] + offsets  # (periods, "on"s)
    starts = begins.ravel()
    ends = np.minimum((begins + pattern[::2]).ravel(), total)
    keep = starts < total
    starts, ends = starts[keep], ends[keep]
    x_at = np.interp(np.concatenate([starts, ends]), s, points[:, 0])
    y_at = np.interp(np.concatenate([starts, ends]), s, points[:, 1])
    n = starts.shape[0]
    first = np.searchsorted(s, starts, side="right")
    last = np.searchsorted(s, ends, side="left")
    return [
        np.vstack([[x_at[k], y_at[k]], points[first[k] : last[k]], [x_at[n + k], y_at[n + k]]])
        for k in range(n)
    ]
