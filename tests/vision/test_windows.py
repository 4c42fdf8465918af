"""Image windows: one per shape, widened and cut to the image; merged only where cheaper."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hil_bench.vision.windows import Window, area_px, merge_windows, shape_windows


def test_a_shape_window_bounds_its_points_with_the_margin() -> None:
    cols = np.array([[10.2, 20.7, 15.0]])
    rows = np.array([[5.5, 9.1, 30.0]])
    assert shape_windows(cols, rows, 100, 100, margin_px=2) == [(8, 3, 24, 33)]


def test_a_shape_window_is_cut_to_the_image_and_a_shape_outside_has_none() -> None:
    cols = np.array([[-40.0, 10.0], [200.0, 300.0]])
    rows = np.array([[90.0, 140.0], [10.0, 20.0]])
    assert shape_windows(cols, rows, 100, 100) == [(0, 88, 13, 100)]


def test_overlapping_windows_merge_and_distant_ones_stay_apart() -> None:
    near = [(0, 0, 50, 50), (20, 20, 70, 70)]  # the union, 4900 px, < 2500 + 2500 + 2000
    assert merge_windows(near, call_cost_px=2000) == [(0, 0, 70, 70)]
    apart = [(0, 0, 50, 50), (40, 40, 90, 90)]  # the union, 8100 px, > 7000: two calls
    assert merge_windows(apart, call_cost_px=2000) == apart
    far = [(0, 0, 20, 20), (300, 300, 320, 320)]
    assert merge_windows(far, call_cost_px=2000) == far


def test_windows_closer_than_one_call_merge() -> None:
    # two 10 x 10 windows 20 px apart: the union (10 x 40) costs less than a second call
    assert merge_windows([(0, 0, 10, 10), (0, 30, 10, 40)], call_cost_px=2000) == [(0, 0, 10, 40)]
    assert merge_windows([(0, 0, 10, 10), (0, 30, 10, 40)], call_cost_px=0) == [
        (0, 0, 10, 10),
        (0, 30, 10, 40),
    ]


_windows = st.lists(
    st.tuples(
        st.integers(0, 500), st.integers(0, 500), st.integers(1, 120), st.integers(1, 120)
    ).map(lambda t: (t[0], t[1], t[0] + t[2], t[1] + t[3])),
    max_size=12,
)


@settings(max_examples=200, deadline=None)
@given(_windows, st.integers(0, 5000))
def test_merged_windows_cover_every_window_and_cost_no_more(
    windows: list[Window], call_cost_px: int
) -> None:
    merged = merge_windows(windows, call_cost_px)
    for w in windows:
        assert any(
            m[0] <= w[0] and m[1] <= w[1] and m[2] >= w[2] and m[3] >= w[3] for m in merged
        ), (w, merged)

    def cost(ws: list[Window]) -> int:
        return sum(area_px(w) for w in ws) + call_cost_px * len(ws)

    assert cost(merged) <= cost(windows)
    for i, a in enumerate(merged):  # no two left that would be cheaper as one
        for b in merged[i + 1 :]:
            union = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
            assert area_px(a) + area_px(b) + call_cost_px <= area_px(union)
