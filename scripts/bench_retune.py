#!/usr/bin/env python3
"""Cost of one retune decision: the controller node's work for a converged estimate.

Usage: ``scripts/bench_retune.py [--seconds 0.5] [--repeats 5] [--schemes irc ...]``. Times
``retune.decide`` (bounds, the rule, the closed-loop stability check) for each scheme with a
rule, at estimates around the default scenario's stage after its payload (505 Hz, zeta 0.01,
sigma 2280, 30 kHz, no DAQ filters), each decision at a slightly different estimate as the
node sees them, for about ``--seconds`` a repeat (pi2's rule alone takes tens of milliseconds).
Prints the best of the repeats in microseconds per decision and, for IRC, what
that costs per 1 ms block at the default scenario's rate of checks (about 53 a simulated
second: the measured accepted tunings of a 40 s run). The first decision compiles the check's
kernels (numba, cached on disk) and is not timed. Figures, not a test (docs/performance.md).
"""
from __future__ import annotations

import argparse
import math
import time

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

from bench_graph import load, machine  # noqa: E402

from nanopos_controller import stability  # noqa: E402
from nanopos_controller.retune import RULES, RigContext, decide  # noqa: E402

FREQUENCY_HZ, ZETA, SIGMA = 505.0, 0.01, 2280.0
CHECKS_PER_SIMULATED_S = 53.0


def best_us(scheme: str, seconds: float, repeats: int, rig: RigContext) -> float:
    omega = 2.0 * math.pi * FREQUENCY_HZ
    best = math.inf
    for _ in range(repeats):
        start, decisions = time.perf_counter(), 0
        while decisions < 3 or time.perf_counter() - start < seconds:
            decide(scheme, omega * (1.0 + 1e-4 * decisions), ZETA, SIGMA, rig=rig)
            decisions += 1
        best = min(best, (time.perf_counter() - start) / decisions)
    return best * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=0.5, help="a repeat's length")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--schemes", nargs="+", default=sorted(RULES), choices=sorted(RULES))
    args = parser.parse_args()
    print(f"machine: {machine()}; {load()}")
    stability.warm_up()
    rig = RigContext(sample_time_s=1.0 / 30000.0)
    for scheme in args.schemes:
        decide(scheme, 2.0 * math.pi * FREQUENCY_HZ, ZETA, SIGMA, rig=rig)
        us = best_us(scheme, args.seconds, args.repeats, rig)
        extra = (f"; {us * CHECKS_PER_SIMULATED_S / 1000.0:.0f} us per 1 ms block at "
                 f"{CHECKS_PER_SIMULATED_S:g} checks a simulated second" if scheme == "irc"
                 else "")
        print(f"  {scheme:10s} {us:7.0f} us a decision{extra}")
    print(f"  {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
