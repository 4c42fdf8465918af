"""One tuning rule for every controller: Optuna, a fixed budget, one stated cost.

``hil-bench tune --controllers broyden,pid --trials 40 --out FILE`` tunes each
controller's free gains (:data:`SPACES`) with Optuna's TPE sampler (seeded, so a rerun
gives the same gains) on ``paper-static`` over seeds 1-3, minimising the mean over the
seeds of

    cost = ITAE + RHO * effort    (+ FAILED for a run that did not settle)

with ``ITAE = sum t_k |e_k| h`` (px s^2, the approach's true error, t from the
approach's start), ``effort = sum |v_k|^2 h`` (mm^2/s, the commanded hand speed) and
``RHO = 0.01``: on ``paper-static`` the paper's ADRC (Table I) has ITAE 720-750 and
effort 23 000, so the effort term is about a quarter of its cost. A run the supervisor
stopped, or that did not settle inside the threshold, adds ``FAILED`` = 10 000. The
calibrated reference (``true_jacobian``) is tuned for speed alone (``RHO = 0``): it
stands for the best a full calibration buys. The gains are then frozen: no other case is
tuned on. The output is a controllers file ``hil-bench compare`` reads.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hil_bench.errors import ConfigError

__all__ = ["FAILED", "RHO", "SPACES", "run_cost", "tune", "write_controllers_file"]

RHO = 0.01
FAILED = 10_000.0
Trial = Any  # optuna.Trial (optuna is imported only when tuning)


def _adrc(trial: Trial) -> dict[str, Any]:
    # Table I: td_r 10, nlsef_k0 30, eso_b1 10, eso_b2 60 (both axes alike); the
    # search is a factor of 3 either way on each
    axis = {
        "td_r": trial.suggest_float("td_r", 10 / 3, 30.0, log=True),
        "nlsef_k0": trial.suggest_float("nlsef_k0", 10.0, 90.0, log=True),
        "eso_b1": trial.suggest_float("eso_b1", 10 / 3, 30.0, log=True),
        "eso_b2": trial.suggest_float("eso_b2", 20.0, 180.0, log=True),
    }
    return {"x": axis, "y": dict(axis)}


def _ladrc(trial: Trial) -> dict[str, Any]:
    return {
        "params": {
            "omega_c_rad_s": trial.suggest_float("omega_c_rad_s", 0.3, 10.0, log=True),
            "k_eso": trial.suggest_float("k_eso", 2.0, 10.0),
        }
    }


def _pid(trial: Trial) -> dict[str, Any]:
    return {
        "params": {
            "kp_mm_s_per_px": trial.suggest_float("kp_mm_s_per_px", 0.1, 10.0, log=True),
            "ki_mm_s2_per_px": trial.suggest_float("ki_mm_s2_per_px", 0.0, 5.0),
            "kd_mm_per_px": trial.suggest_float("kd_mm_per_px", 0.0, 1.0),
        }
    }


def _broyden(trial: Trial) -> dict[str, Any]:
    return {
        "params": {
            "gain_per_s": trial.suggest_float("gain_per_s", 0.2, 10.0, log=True),
            "forgetting": trial.suggest_float("forgetting", 0.9, 1.0),
            "min_motion_mm": trial.suggest_float("min_motion_mm", 0.1, 5.0, log=True),
            "p0_per_mm2": trial.suggest_float("p0_per_mm2", 1e-3, 1.0, log=True),
        }
    }


def _kalman(trial: Trial) -> dict[str, Any]:
    return {
        "params": {
            "gain_per_s": trial.suggest_float("gain_per_s", 0.2, 10.0, log=True),
            "process_noise": trial.suggest_float("process_noise", 1e-7, 1e-2, log=True),
            "p0": trial.suggest_float("p0", 1e-4, 1.0, log=True),
        }
    }


def _true_jacobian(trial: Trial) -> dict[str, Any]:
    return {"params": {"gain_per_s": trial.suggest_float("gain_per_s", 0.2, 10.0, log=True)}}


def _adrc_tuned(trial: Trial) -> dict[str, Any]:
    return {"preset": "table1", **_adrc(trial)}


#: each controller's kind and free gains with their ranges (the speed limits are fixed)
SPACES: dict[str, tuple[str, Callable[[Trial], dict[str, Any]]]] = {
    "adrc_tuned": ("adrc", _adrc_tuned),
    "ladrc": ("ladrc", _ladrc),
    "pid": ("pid", _pid),
    "broyden": ("broyden", _broyden),
    "broyden_dynamic": ("broyden_dynamic", _broyden),
    "kalman": ("kalman", _kalman),
    "true_jacobian": ("true_jacobian", _true_jacobian),
}


def run_cost(
    overrides: Sequence[str], seed: int, scenario: str = "paper-static", rho: float = RHO
) -> float:
    """One run's cost (see the module docstring)."""
    import numpy as np

    from hil_bench.compare import approach_speed_mm_s
    from hil_bench.runner import run_scenario
    from hil_bench.scenarios import load_scenario

    scenario_spec, path = load_scenario(
        scenario, [*overrides, f"run.seed={seed}", "expect={}", "run.time_mode=lockstep"]
    )
    with tempfile.TemporaryDirectory() as tmp:
        result = run_scenario(scenario_spec, Path(tmp) / "r", base_dir=path.parent, figures=False)
        columns = result.columns
    h = scenario_spec.controller.period_s
    approach = np.asarray(columns["sample"]) >= 0
    t_s = np.asarray(columns["t_s"], dtype=float)[approach]
    error = np.asarray(columns["true_error_px"], dtype=float)[approach]
    itae = float(np.nansum(t_s * np.abs(error)) * h)
    effort = float(np.sum(approach_speed_mm_s(columns) ** 2) * h)
    cost = itae + rho * effort
    if result.stop is not None or result.summary.samples_to_settle is None:
        cost += FAILED
    return cost if math.isfinite(cost) else FAILED * 10


def _overrides(kind: str, values: dict[str, Any]) -> list[str]:
    from hil_bench.compare import controller_entry

    return list(controller_entry("tuning", {"kind": kind, **values}, "tuning").overrides)


def tune(
    name: str, trials: int, seeds: Sequence[int] = (1, 2, 3), sampler_seed: int = 0
) -> dict[str, Any]:
    """Tune one controller of :data:`SPACES`; its controllers-file entry (with its cost)."""
    try:
        import optuna
    except ImportError:
        raise ConfigError(
            'hil-bench tune needs optuna: pip install -e ".[tune]" (or ".[dev]")'
        ) from None
    if name not in SPACES:
        raise ConfigError(
            f"--controllers: {name!r} has no tuning space; known: {', '.join(SPACES)}"
        )
    kind, space = SPACES[name]
    rho = 0.0 if name == "true_jacobian" else RHO  # the reference: speed alone
    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def objective(trial: Trial) -> float:
        values = space(trial)
        try:
            overrides = _overrides(kind, values)
            return sum(run_cost(overrides, seed, rho=rho) for seed in seeds) / len(seeds)
        except ConfigError:  # gains the law refuses (an ESO too fast for the period)
            return 10 * FAILED

    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    study.optimize(objective, n_trials=trials)
    best = space(optuna.trial.FixedTrial(study.best_params))
    return {"kind": kind, **best, "cost": study.best_value, "rho": rho, "trials": trials}


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))


def write_controllers_file(path: Path, entries: dict[str, dict[str, Any]], header: str) -> Path:
    """Write ``entries`` (name -> kind, tables, scalars) as a controllers file."""
    lines = [f"# {line}" for line in header.splitlines()]
    for name, entry in entries.items():
        lines.append("")
        lines.append(f"[{name}]")
        tables = {k: v for k, v in entry.items() if isinstance(v, dict)}
        for key, value in entry.items():
            if not isinstance(value, dict):
                lines.append(f"{key} = {_toml_value(value)}")
        for key, table in tables.items():
            lines.append(f"[{name}.{key}]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
