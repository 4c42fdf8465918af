"""The ADRC on its own: ``hil-bench presets``, ``period`` and ``ideal``."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .options import Subcommands

__all__ = ["add_ideal", "add_period", "add_presets"]


def _cmd_presets(args: argparse.Namespace) -> int:
    from hil_bench.adrc import load_presets

    library = load_presets(args.file)
    for name, params in sorted(library.controllers.items()):
        print(f"{name}: {library.descriptions.get(name, '')}")
        for axis in ("x", "y"):
            values = getattr(params, axis).to_dict()
            text = ", ".join(f"{k}={v}" for k, v in values.items() if v is not None)
            print(f"  {axis}: {text}")
    return 0


def _cmd_period(args: argparse.Namespace) -> int:
    from hil_bench.adrc import load_presets
    from hil_bench.adrc.stability import assess_period, longest_period_s

    params = load_presets(args.file).controller(args.preset)
    j_true = ((args.j11, args.j12), (args.j21, args.j22))
    stable = longest_period_s(params, j_true, non_alternating=False)
    smooth = longest_period_s(params, j_true)
    print(f"preset {args.preset} on a plant with J = {j_true} px/mm (linearised in the fal bands):")
    print(
        f"  stable for h below {stable * 1e3:.1f} ms; non-alternating below {smooth * 1e3:.1f} ms"
    )
    if args.h is not None:
        result = assess_period(params, args.h, j_true)
        verdict = (
            "non-alternating"
            if result.non_alternating
            else ("stable but alternating" if result.stable else "UNSTABLE")
        )
        print(
            f"  h = {args.h * 1e3:.1f} ms: spectral radius {result.spectral_radius:.4f}, "
            f"min real part {result.min_real_part:+.4f} -> {verdict}"
        )
    return 0


def _cmd_ideal(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    from hil_bench.runner.ideal import IdealSetup, run_ideal

    setup = IdealSetup(
        preset=args.preset,
        presets_file=args.file,
        period_s=args.period_s,
        duration_s=args.duration_s,
        start_px=(args.start[0], args.start[1]),
        target_px=(args.target[0], args.target[1]),
        threshold_px=args.threshold_px,
        j_px_per_mm=((args.j11, args.j12), (args.j21, args.j22)),
        noise_px_s=args.noise_px_s,
        seed=args.seed,
    )
    with tempfile.TemporaryDirectory() as tmp:
        result = run_ideal(setup, Path(args.out) if args.out else Path(tmp))
    s = result.summary
    final = "n/a" if s.final_error_px is None else f"{s.final_error_px:.3f}"
    tail = "n/a" if s.mean_error_tail_px is None else f"{s.mean_error_tail_px:.3f}"
    print(
        f"ideal plant p' = J u + w, J = {setup.j_px_per_mm}, preset {setup.preset}, "
        f"h = {setup.period_s} s (loopback driver, lockstep)"
    )
    print(
        f"  hand {setup.start_px} -> target {setup.target_px} over {setup.duration_s} s "
        f"({s.samples} samples)"
    )
    print(f"  samples to {setup.threshold_px} px: {s.samples_to_threshold}")
    print(f"  final error {final} px; mean error over the last {s.tail_s:g} s {tail} px")
    return 0


def _add_plant_jacobian(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--j11", type=float, default=0.47, help="true J11, px/mm")
    parser.add_argument("--j12", type=float, default=0.1, help="true J12, px/mm")
    parser.add_argument("--j21", type=float, default=0.1, help="true J21, px/mm")
    parser.add_argument("--j22", type=float, default=0.47, help="true J22, px/mm")


def add_presets(sub: Subcommands) -> None:
    """``hil-bench presets``."""
    presets = sub.add_parser("presets", help="list the ADRC parameter presets")
    presets.add_argument("--file", help="a user preset file (TOML) to add")
    presets.set_defaults(func=_cmd_presets)


def add_period(sub: Subcommands) -> None:
    """``hil-bench period``."""
    period = sub.add_parser("period", help="discrete stability of a preset at sampling periods")
    period.add_argument("preset", nargs="?", default="table1")
    period.add_argument("--h", type=float, help="a period to assess, s")
    period.add_argument("--file", help="a user preset file (TOML) to add")
    _add_plant_jacobian(period)
    period.set_defaults(func=_cmd_period)


def add_ideal(sub: Subcommands) -> None:
    """``hil-bench ideal``."""
    ideal = sub.add_parser("ideal", help="run the ADRC on the ideal plant p' = J u + w")
    ideal.add_argument("preset", nargs="?", default="table1")
    ideal.add_argument("--period-s", type=float, default=0.02)
    ideal.add_argument("--duration-s", type=float, default=12.0)
    ideal.add_argument("--start", type=float, nargs=2, default=(0.0, 0.0), metavar=("X", "Y"))
    ideal.add_argument("--target", type=float, nargs=2, default=(200.0, -100.0), metavar=("X", "Y"))
    ideal.add_argument("--threshold-px", type=float, default=10.0)
    ideal.add_argument("--noise-px-s", type=float, default=5.0, help="disturbance clip, px/s")
    ideal.add_argument("--seed", type=int, default=1)
    ideal.add_argument("--file", help="a user preset file (TOML) to add")
    ideal.add_argument("--out", help="keep the run log in this folder (default: not kept)")
    _add_plant_jacobian(ideal)
    ideal.set_defaults(func=_cmd_ideal)
