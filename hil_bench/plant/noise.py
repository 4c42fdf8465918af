"""Seeded image noise: normal, clipped per axis (the paper's "max magnitude +-5 px")."""

from __future__ import annotations

import numpy as np

_BLOCK_PAIRS = 256  # draws are taken from the generator this many pairs at a time


class ImageNoise:
    """Draws (2,) px noise vectors, N(0, sigma_px) clipped to +-clip_px per axis.

    The generator's normals are drawn in blocks (numpy's ``Generator.normal`` gives the
    same sequence drawn one pair or a block at a time), so a sample costs a list index
    instead of a numpy call.
    """

    def __init__(self, sigma_px: float, clip_px: float, seed: int) -> None:
        self.sigma_px = sigma_px
        self.clip_px = clip_px
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._block: list[float] = []
        self._next = 0

    def reset(self) -> None:
        """Restart the sequence from the seed."""
        self._rng = np.random.default_rng(self.seed)
        self._block = []
        self._next = 0

    def sample_pair_px(self) -> tuple[float, float]:
        """One noise vector as two plain floats, px."""
        if self.sigma_px == 0.0:
            return 0.0, 0.0
        i = self._next
        if i >= len(self._block):
            clip = self.clip_px
            draws = self._rng.normal(0.0, self.sigma_px, size=2 * _BLOCK_PAIRS)
            self._block = np.clip(draws, -clip, clip).tolist()
            i = 0
        self._next = i + 2
        return self._block[i], self._block[i + 1]
