#!/usr/bin/env python3
"""Cost of the RLS resonance trackers per sample, fed in blocks as the estimator node feeds them.

Usage: ``scripts/bench_rls.py [--seconds 1.0] [--repeats 5]``. Prints microseconds per sample
for blocks of 30 and 300 samples, for every method, on the seed 001 stage (56 Hz, zeta 0.01)
driven by unit Gaussian noise at 10 kHz with white sensor noise at 40 dB SNR. The first call
compiles the kernel (numba, cached on disk) and is not timed. The budget is 1 us per sample.
"""
from __future__ import annotations

import argparse
import math
import sys
import time

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_estimator.rls import (  # noqa: E402
    DeltaRlsTracker,
    FfRlsTracker,
    RlsTracker,
    VffRlsTracker,
)
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.reference import Constant  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1e-4
OMEGA_RAD_S = 2 * math.pi * 56.0
BUDGET_US = 1.0
TRACKERS = (RlsTracker, FfRlsTracker, VffRlsTracker, DeltaRlsTracker)


def record(seconds: float):
    """Open-loop identification record (``u = r2``, unit variance) at 40 dB SNR."""
    plant = ModalPlant.from_arrays([OMEGA_RAD_S], [0.01], [OMEGA_RAD_S])
    n = int(round(seconds / SAMPLE_TIME_S))

    def run(noise_std_v):
        daq = DaqChain(dac=Converter(0), adc=Converter(0), sensor_noise_std_v=noise_std_v)
        loop = SampleLoop(plant, daq, SAMPLE_TIME_S, Constant(0.0), seed=0,
                          identification_std_v=1.0)
        block = loop.run_block(n)
        return block.actuator_v, block.sensor_v

    _, clean = run(0.0)
    return run(float(np.sqrt(np.mean(clean**2))) / 1e2)


def us_per_sample(cls, u, y, block: int, repeats: int) -> float:
    """Best of ``repeats`` passes over the record in blocks of ``block`` samples."""
    cls(SAMPLE_TIME_S).update(u[:block], y[:block])  # compile
    best = np.inf
    for _ in range(repeats):
        tracker = cls(SAMPLE_TIME_S)
        start = time.perf_counter()
        for k in range(0, len(u), block):
            tracker.update(u[k:k + block], y[k:k + block])
        best = min(best, time.perf_counter() - start)
    return best / len(u) * 1e6


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="record length (s)")
    parser.add_argument("--repeats", type=int, default=5, help="timed passes (best is kept)")
    args = parser.parse_args(argv)
    u, y = record(args.seconds)
    print(f"RLS trackers, {len(u)} samples at {1 / SAMPLE_TIME_S / 1e3:g} kHz, "
          f"best of {args.repeats} (budget {BUDGET_US:g} us/sample)")
    worst = 0.0
    for cls in TRACKERS:
        for block in (30, 300):
            cost = us_per_sample(cls, u, y, block, args.repeats)
            worst = max(worst, cost)
            print(f"  {cls.__name__:16s} method={cls.method:5s} block={block:4d}: "
                  f"{cost:6.3f} us/sample")
    print("within budget" if worst <= BUDGET_US else "OVER BUDGET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
