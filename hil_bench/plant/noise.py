"""Seeded image noise: normal, clipped per axis (the paper's "max magnitude +-5 px")."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class ImageNoise:
    """Draws (2,) px noise vectors, N(0, sigma_px) clipped to +-clip_px per axis."""

    def __init__(self, sigma_px: float, clip_px: float, seed: int) -> None:
        self.sigma_px = sigma_px
        self.clip_px = clip_px
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Restart the sequence from the seed."""
        self._rng = np.random.default_rng(self.seed)

    def sample_px(self) -> FloatArray:
        """One noise vector (2,) px."""
        return np.array(self.sample_pair_px())

    def sample_pair_px(self) -> tuple[float, float]:
        """One noise vector as two plain floats, px (the same draws as :meth:`sample_px`)."""
        if self.sigma_px == 0.0:
            return 0.0, 0.0
        x, y = self._rng.normal(0.0, self.sigma_px, size=2).tolist()
        clip = self.clip_px
        return min(max(x, -clip), clip), min(max(y, -clip), clip)
