"""The GUI is refused with one line where no X server answers (PyBullet would exit)."""

from __future__ import annotations

import pytest

from hil_bench.errors import ConfigError
from hil_bench.plant.display import require_display


def test_no_display_at_all_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(ConfigError, match="DISPLAY is not set"):
        require_display()


@pytest.mark.parametrize("display", [":97", "unix:97.0", "127.0.0.1:97", "garbage"])
def test_a_display_with_no_x_server_behind_it_is_refused(
    monkeypatch: pytest.MonkeyPatch, display: str
) -> None:
    monkeypatch.setenv("DISPLAY", display)
    with pytest.raises(ConfigError, match=f"no X server answers on DISPLAY={display}"):
        require_display()
