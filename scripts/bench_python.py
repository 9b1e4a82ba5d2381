"""Benchmark: a 150 s batch run of the observer through Python (clutch.run_observer: the
numpy conversion in, the Rust loop with the GIL released, the named arrays out) against the
same Rust loop timed inside Rust (clutch._clutch.time_observer: estimates collected into a
Vec, no Python at all). Prints both times and their ratio; the target is within 1.5x.

    .venv/bin/python scripts/bench_python.py [--duration 150] [--repeat 5]

A script, not a test: timings depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import time

import clutch
from clutch import _clutch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=150.0, help="simulated time, s (default 150)")
    ap.add_argument("--repeat", type=int, default=5, help="runs of each; the best is reported (default 5)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    run = clutch.simulate(clutch.Scenario.realistic(duration=args.duration))
    sim = time.perf_counter() - t0
    n = len(run)
    print(f"simulate: {n} samples ({args.duration:g} s realistic scenario) in {sim:.3f} s")

    for order in ("full", "reduced"):
        cfg = clutch.Config(order=order)
        best_py = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            clutch.run_observer(cfg, run.y_meas, run.u_supp, run.u_ex)
            best_py = min(best_py, time.perf_counter() - t0)
        best_rust = _clutch.time_observer(cfg, run.y_meas, run.u_supp, run.u_ex, args.repeat)
        print(
            f"{order:>7} order: Python batch {best_py * 1e3:8.1f} ms   Rust loop {best_rust * 1e3:8.1f} ms   "
            f"ratio {best_py / best_rust:5.2f}x   ({best_py / n * 1e9:5.0f} ns/sample through Python)"
        )


if __name__ == "__main__":
    main()
