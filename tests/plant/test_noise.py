"""Seeded clipped image noise, added to the measured hand only."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from hil_bench.plant import Plant
from hil_bench.plant.noise import ImageNoise


def test_noise_is_seeded_clipped_and_restartable() -> None:
    noise = ImageNoise(sigma_px=5.0 / 3.0, clip_px=5.0, seed=3)
    first = np.array([noise.sample_pair_px() for _ in range(2000)])
    noise.reset()
    again = np.array([noise.sample_pair_px() for _ in range(2000)])
    assert_allclose(first, again, atol=0.0)
    assert np.max(np.abs(first)) <= 5.0
    assert_allclose(first.std(axis=0), 5.0 / 3.0, rtol=0.08)


def test_block_drawn_noise_is_the_generator_sequence_pair_by_pair() -> None:
    noise = ImageNoise(sigma_px=2.0, clip_px=3.0, seed=11)
    rng = np.random.default_rng(11)
    for _ in range(600):  # across two block boundaries
        expected = np.clip(rng.normal(0.0, 2.0, size=2), -3.0, 3.0)
        assert noise.sample_pair_px() == (expected[0], expected[1])


def test_observation_adds_noise_to_hand_only(plant: Plant) -> None:
    plant.reset_hand_mm([100.0, -250.0, 0.0])
    obs = plant.observe("analytic")
    assert_allclose(np.subtract(obs.hand_px, obs.noise_px), plant.hand_image_px(), atol=1e-12)
    assert_allclose(obs.target_px, plant.target_image_px(), atol=1e-12)
    assert np.all(np.abs(obs.noise_px) <= 5.0)
