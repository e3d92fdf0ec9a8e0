#!/usr/bin/env python3
"""Cost of the algebraic estimator per sample, fed in blocks as the estimator node feeds it.

Usage: ``scripts/bench_estimator.py [--seconds 1.0] [--repeats 5]``. Prints microseconds per
sample for blocks of 30 samples (1 ms at 30 kHz, the default block) and 300 samples, for both
variants, on a 35 Hz triangle through the Table I X axis at 60 dB SNR. The first call compiles
the kernel (numba, cached on disk) and is not timed. The budget is 1 us per sample.
"""
from __future__ import annotations

import argparse
import sys
import time

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_estimator.algebraic import AlgebraicEstimator  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1.0 / 30000.0
BUDGET_US = 1.0


def record(seconds: float):
    """Open-loop triangle record with white sensor noise at 60 dB SNR."""
    plant = load_plant("seed000_x")
    reference = Triangle(amplitude_v=0.2, frequency_hz=35.0)
    n = int(round(seconds / SAMPLE_TIME_S))

    def run(noise_std_v):
        daq = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0),
                       sensor_noise_std_v=noise_std_v)
        block = SampleLoop(plant, daq, SAMPLE_TIME_S, reference, seed=0).run_block(n)
        return block.actuator_v, block.sensor_v

    _, clean = run(0.0)
    return run(float(np.sqrt(np.mean(clean**2))) / 1e3)


def us_per_sample(u, y, block: int, repeats: int, **settings) -> float:
    """Best of ``repeats`` passes over the record in blocks of ``block`` samples."""
    AlgebraicEstimator(SAMPLE_TIME_S, **settings).update(u[:block], y[:block])  # compile
    best = np.inf
    for _ in range(repeats):
        estimator = AlgebraicEstimator(SAMPLE_TIME_S, **settings)
        start = time.perf_counter()
        for k in range(0, len(u), block):
            estimator.update(u[k:k + block], y[k:k + block])
        best = min(best, time.perf_counter() - start)
    return best / len(u) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="record length (s)")
    parser.add_argument("--repeats", type=int, default=5, help="timed passes (best is kept)")
    args = parser.parse_args(argv)
    u, y = record(args.seconds)
    print(f"algebraic estimator, {len(u)} samples at {1 / SAMPLE_TIME_S / 1e3:g} kHz, "
          f"best of {args.repeats} (budget {BUDGET_US:g} us/sample)")
    worst = 0.0
    for variant in ("refined", "paper"):
        for block in (30, 300):
            cost = us_per_sample(u, y, block, args.repeats, variant=variant)
            worst = max(worst, cost)
            print(f"  variant={variant:8s} block={block:4d}: {cost:6.3f} us/sample")
    print("within budget" if worst <= BUDGET_US else "OVER BUDGET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
