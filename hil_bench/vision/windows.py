"""The image windows worth rendering: rectangles that hold every shape, merged where cheaper.

Pure integer geometry on pixel indices (column right, row down, a pixel's centre
at its index). A window is ``(col0, row0, col1, row1)``, half-open: columns
``col0 .. col1 - 1``. Rendering a window costs about its area plus a fixed cost per
call (``call_cost_px``, in pixels' worth of time: ~0.07 ms, ~2000 px here), so two
windows are merged when their union costs less than rendering both.
"""

from __future__ import annotations

import math

from hil_bench.types import FloatArray

__all__ = ["Window", "area_px", "merge_windows", "shape_windows"]

Window = tuple[int, int, int, int]
"""``(col0, row0, col1, row1)``, half-open, px."""


def area_px(window: Window) -> int:
    """The window's pixels."""
    return (window[2] - window[0]) * (window[3] - window[1])


def shape_windows(
    cols: FloatArray, rows: FloatArray, width_px: int, height_px: int, margin_px: int = 2
) -> list[Window]:
    """One window per shape: its points' (N, K) ``cols`` and ``rows`` (pixel index units)
    bounded, widened by ``margin_px`` on every side and cut to the image; shapes wholly
    outside the image give none."""
    windows: list[Window] = []
    col_lo, col_hi = cols.min(axis=1), cols.max(axis=1)
    row_lo, row_hi = rows.min(axis=1), rows.max(axis=1)
    for c_lo, c_hi, r_lo, r_hi in zip(col_lo, col_hi, row_lo, row_hi, strict=True):
        c0 = max(0, math.floor(c_lo) - margin_px)
        c1 = min(width_px, math.ceil(c_hi) + margin_px + 1)
        r0 = max(0, math.floor(r_lo) - margin_px)
        r1 = min(height_px, math.ceil(r_hi) + margin_px + 1)
        if c1 > c0 and r1 > r0:
            windows.append((c0, r0, c1, r1))
    return windows


def _union(a: Window, b: Window) -> Window:
    return min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])


def merge_windows(windows: list[Window], call_cost_px: int = 2000) -> list[Window]:
    """Merge two windows wherever their union costs less than both (``area(a) + area(b) +
    call_cost_px > area(a | b)``), until no two windows left would: each window in turn
    absorbs every kept window it should, then is kept."""
    kept: list[Window] = []
    for window in windows:
        merged = True
        while merged:
            merged = False
            for k, other in enumerate(kept):
                union = _union(window, other)
                if area_px(window) + area_px(other) + call_cost_px > area_px(union):
                    window = union
                    del kept[k]
                    merged = True
                    break
        kept.append(window)
    return kept
