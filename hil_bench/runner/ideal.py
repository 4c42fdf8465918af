"""``hil-bench ideal``: the ADRC on the ideal plant ``p' = J u + w``, through the same loop
and runner as any run (the ``loopback`` driver, whose plant is
:class:`~hil_bench.ideal_plant.IdealImagePlant`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hil_bench.runner.run import RunResult, run_scenario
from hil_bench.scenarios.schema import Scenario


@dataclass(frozen=True, slots=True)
class IdealSetup:
    """An ideal-plant run.

    Attributes:
        preset: the ADRC preset; ``presets_file`` a user file that adds presets.
        period_s: sampling period, s; ``duration_s`` the run's length, s.
        start_px, target_px: hand start and static target, px.
        threshold_px: the "arrived" threshold, px.
        j_px_per_mm: the true 2x2 Jacobian in paired axes, px/mm.
        noise_px_s: clip of the seeded disturbance w per axis, px/s.
        seed: its seed.
    """

    preset: str = "table1"
    presets_file: str | None = None
    period_s: float = 0.02
    duration_s: float = 12.0
    start_px: tuple[float, float] = (0.0, 0.0)
    target_px: tuple[float, float] = (200.0, -100.0)
    threshold_px: float = 10.0
    j_px_per_mm: tuple[tuple[float, float], tuple[float, float]] = ((0.47, 0.1), (0.1, 0.47))
    noise_px_s: float = 5.0
    seed: int = 1

    def driver_uri(self) -> str:
        """The loopback URI of this plant: its J (image x, y rows over robot x, y) and w."""
        (j11, j12), (j21, j22) = self.j_px_per_mm
        return (
            f"loopback?j11={j11!r}&j12={j12!r}&j13=0&j21={j21!r}&j22={j22!r}&j23=0"
            f"&disturbance_clip_px_s={self.noise_px_s!r}"
        )

    def scenario(self) -> Scenario:
        """The scenario of this run (pairing image x -> +x, image y -> +y)."""
        return Scenario.model_validate(
            {
                "name": "ideal",
                "description": "the ADRC on the ideal plant p' = J u + w",
                "plant": {
                    "hand_start_px": list(self.start_px),
                    "target": {"kind": "static", "position_px": list(self.target_px)},
                },
                "controller": {
                    "preset": self.preset,
                    "presets_file": self.presets_file,
                    "period_s": self.period_s,
                    "pairing": {"x": "+x", "y": "+y"},
                },
                "run": {
                    "duration_s": self.duration_s,
                    "threshold_px": self.threshold_px,
                    "driver": self.driver_uri(),
                    "seed": self.seed,
                },
            }
        )


def run_ideal(setup: IdealSetup, out_dir: Path) -> RunResult:
    """Run ``setup`` through the runner; its log and meta go to ``out_dir``."""
    return run_scenario(setup.scenario(), out_dir, figures=False)
