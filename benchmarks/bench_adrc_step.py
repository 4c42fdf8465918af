"""Microseconds per controller step: our nonlinear ADRC against pyadrc's linear ADRC.

Each controller runs the same closed loop on the same first-order plant
``p' = J u`` (J = 0.47 px/mm per axis, J_hat = 0.9, h = 20 ms, step from 0 to
200 px then back, repeated) and only the controller call is timed, with
``time.perf_counter_ns`` around each call (the timer's own cost, measured and
printed, is the same for every controller and is subtracted). Controllers are
interleaved round by round so that machine noise hits them alike; the script
prints the median over rounds of each one's mean per-step cost and the ratios.

    .venv/bin/python benchmarks/bench_adrc_step.py [--steps N] [--rounds R]

pyadrc (``pyadrc.StateSpace``, order 1) comes with the ``dev`` extra.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from hil_bench.adrc import AxisADRC, ImageSpaceADRC, controller_preset

H = 0.02
J = 0.47


def _reference(k: int) -> float:
    return 200.0 if (k // 500) % 2 == 0 else 0.0


def _timer_overhead_ns(samples: int = 200_000) -> float:
    clock = time.perf_counter_ns
    start = clock()
    for _ in range(samples):
        clock()
    return (clock() - start) / samples


def _time_axis(steps: int, make: Callable[[], Callable[[float, float], float]]) -> float:
    """Mean ns per call of a one-axis step ``(ref, y) -> u`` in closed loop."""
    step = make()
    clock = time.perf_counter_ns
    p = 0.0
    spent = 0
    for k in range(steps):
        ref = _reference(k)
        t0 = clock()
        u = step(ref, p)
        spent += clock() - t0
        p += H * J * u
    return spent / steps


def _ours_axis() -> Callable[[float, float], float]:
    return AxisADRC(controller_preset("table1").x, H).step


def _pyadrc_axis() -> Callable[[float, float], float]:
    import pyadrc

    controller = pyadrc.StateSpace(order=1, delta=H, b0=0.9, w_cl=4.0, k_eso=5.0)
    last_u = [0.0]

    def step(ref: float, y: float) -> float:
        last_u[0] = float(controller(y, last_u[0], ref))
        return last_u[0]

    return step


def _time_two_axis(steps: int, kind: str) -> float:
    """Mean ns per call of a two-axis step in closed loop."""
    clock = time.perf_counter_ns
    p = [0.0, 0.0]
    spent = 0
    if kind == "ours":
        controller = ImageSpaceADRC(controller_preset("table1"), H)
        step2 = controller.step
        for k in range(steps):
            ref = (_reference(k), -_reference(k) / 2.0)
            t0 = clock()
            ux, uy = step2(ref, (p[0], p[1]))
            spent += clock() - t0
            p[0] += H * J * ux
            p[1] += H * J * uy
        return spent / steps
    x, y = _pyadrc_axis(), _pyadrc_axis()
    for k in range(steps):
        ref_x, ref_y = _reference(k), -_reference(k) / 2.0
        t0 = clock()
        ux = x(ref_x, p[0])
        uy = y(ref_y, p[1])
        spent += clock() - t0
        p[0] += H * J * ux
        p[1] += H * J * uy
    return spent / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per round")
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds")
    args = parser.parse_args()

    overhead = _timer_overhead_ns()
    results: dict[str, list[float]] = {k: [] for k in ("ours1", "py1", "ours2", "py2")}
    for _ in range(args.rounds):
        results["ours1"].append(_time_axis(args.steps, _ours_axis) - overhead)
        results["py1"].append(_time_axis(args.steps, _pyadrc_axis) - overhead)
        results["ours2"].append(_time_two_axis(args.steps, "ours") - overhead)
        results["py2"].append(_time_two_axis(args.steps, "pyadrc") - overhead)
    med = {k: statistics.median(v) / 1000.0 for k, v in results.items()}
    print(f"timer overhead subtracted: {overhead:.0f} ns per call")
    print(f"{args.rounds} interleaved rounds of {args.steps} closed-loop steps; medians:")
    print(
        f"  one axis : ours {med['ours1']:.2f} us/step   pyadrc.StateSpace(order=1) "
        f"{med['py1']:.2f} us/step   ratio ours/pyadrc {med['ours1'] / med['py1']:.3f}"
    )
    print(
        f"  two axes : ours {med['ours2']:.2f} us/step   2 x pyadrc.StateSpace "
        f"{med['py2']:.2f} us/step   ratio ours/pyadrc {med['ours2'] / med['py2']:.3f}"
    )
    target = "met" if med["ours1"] <= 0.5 * med["py1"] else "NOT met"
    print(f"target (one-axis step at most half of pyadrc's): {target}")


if __name__ == "__main__":
    main()
