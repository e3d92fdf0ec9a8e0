#!/usr/bin/env python3
"""Benchmark of the rig's sample loop: simulated seconds per wall second at 30 kHz for the
4-mode X axis with the DAQ chain (16-bit converters, sensor noise, 2nd-order Butterworth
reconstruction and anti-aliasing filters at 10 kHz), per control law and block size, against
scipy.signal.dlsim on the same linear system (no quantisation, no control law) in the same run.

    python scripts/bench_rig.py [--seconds 5]
"""
import argparse
import time

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from nanopos_controller.laws import LAWS  # noqa: E402
from nanopos_plant.chain import discretise_chain  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_RATE_HZ = 30000.0


def _rig_factor(law: str, block: int, seconds: float, daq, plant) -> float:
    loop = SampleLoop(plant, daq, 1 / SAMPLE_RATE_HZ, Triangle(0.2, 35.0), scheme=law)
    loop.warm_up()
    loop.run_block(block)
    n_blocks = max(1, int(seconds * SAMPLE_RATE_HZ / block))
    start = time.perf_counter()
    for _ in range(n_blocks):
        loop.run_block(block)
    wall = time.perf_counter() - start
    return n_blocks * block / SAMPLE_RATE_HZ / wall


def _dlsim_factor(seconds: float, daq, plant) -> float:
    chain = discretise_chain(plant, daq, 1 / SAMPLE_RATE_HZ)
    n = int(seconds * SAMPLE_RATE_HZ)
    system = (chain.a, np.column_stack([chain.b_u, chain.b_n]), chain.c[None, :],
              np.array([[0.0, chain.d_n]]), 1 / SAMPLE_RATE_HZ)
    u = np.column_stack([Triangle(0.2, 35.0).evaluate(np.arange(n) / SAMPLE_RATE_HZ),
                         np.random.default_rng(0).standard_normal(n) * 1e-4])
    start = time.perf_counter()
    signal.dlsim(system, u)
    return n / SAMPLE_RATE_HZ / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per case")
    args = parser.parse_args()
    plant = load_plant("seed000_x")
    daq = DaqChain(dac=Converter(16), adc=Converter(16), sensor_noise_std_v=1e-4,
                   reconstruction_cutoff_hz=10e3, anti_aliasing_cutoff_hz=10e3)
    dlsim = _dlsim_factor(args.seconds, daq, plant)
    n_states = discretise_chain(plant, daq, 1 / SAMPLE_RATE_HZ).a.shape[0]
    print(f"4-mode X axis + DAQ chain ({n_states}"
          f" states), {SAMPLE_RATE_HZ:g} Hz, {args.seconds:g} simulated s per case")
    print(f"scipy.signal.dlsim (linear part only): {dlsim:8.1f} x real time")
    print(f"{'law':<12}{'block':>8}{'x real time':>14}{'ratio to dlsim':>16}")
    for law in sorted(LAWS):
        for block in (30, 300, 3000):
            factor = _rig_factor(law, block, args.seconds, daq, plant)
            print(f"{law:<12}{block:>8}{factor:>14.1f}{factor / dlsim:>16.2f}")


if __name__ == "__main__":
    main()
