"""``nanopos identify RUN``: the modal stage fitted to a recording's actuator and sensor.

Any recording whose actuator voltage excites the band (a chirp: ``config/scenarios/chirp.yaml``
is seed 000's 10-1800 Hz, 0.2 V sweep) gives its axis's modes through
``nanopos_plant.identify.identify`` (H1 with coherence, peak picking, then a least-squares fit
with the zero-order hold; docs/identify.md). The recorded truth (the rig's ``truth`` at the
start) is printed beside the fit, as seed 000's Table I is beside its Fig. 2. The recording is
read by ``recording.read_recording``.
"""
from __future__ import annotations

import math
import sys

from nanopos_plant.identify import identify

from .bag import resolve_recording
from .recording import read_recording

__all__ = ["axis_records", "identify_recording"]


def axis_records(recording, namespace: str = "/x"):
    """``(actuator_v, sensor_v, sample_time_s, truth)`` of one axis of a recording; ``truth``
    is the first recorded ``truth`` (a ``recording.TruthRecord``, None if there is none)."""
    axis = read_recording(resolve_recording(recording)).axes.get(namespace.rstrip("/") or "/")
    if axis is None or not axis.blocks:
        raise ValueError(f"recording {recording}: no {namespace.rstrip('/')}/sensor blocks")
    return (axis.actuator_v, axis.sensor_v, axis.sample_time_s,
            axis.truth[0] if axis.truth else None)


def identify_recording(recording, *, namespace: str = "/x", n_modes: int = 4,
                       band_hz=(10.0, 1800.0), segment_s: float = 0.5, out=sys.stdout) -> int:
    """Fit ``n_modes`` modes over ``band_hz`` to one axis of ``recording`` (H1 from Hann
    segments of ``segment_s``) and print them beside the recorded truth."""
    u, y, sample_time_s, truth = axis_records(recording, namespace)
    segment = int(round(segment_s / sample_time_s))
    if not 4 <= segment <= u.size:
        raise ValueError(f"--segment {segment_s:g} s: must be shorter than the record "
                         f"({u.size * sample_time_s:g} s)")
    fit = identify(u, y, sample_time_s, n_modes=n_modes, band_hz=band_hz,
                   segment_samples=segment)
    print(f"{namespace}: {n_modes} modes fitted over {band_hz[0]:g}-{band_hz[1]:g} Hz, "
          f"{u.size * sample_time_s:.3f} s at {1 / sample_time_s:g} Hz, {fit.frf.segments} "
          f"segments of {segment_s:g} s; relative RMS misfit {fit.relative_rms:.4f}", file=out)
    header = "mode  f (Hz)      zeta       sigma"
    known = truth is not None and len(truth.omega_n_rad_s) >= 1
    print(f"  {header}" + ("   |  recorded truth: f (Hz)   zeta       sigma" if known else ""),
          file=out)
    for i, mode in enumerate(fit.plant.modes):
        line = (f"  {i + 1:>4}  {mode.omega_n_rad_s / (2 * math.pi):9.2f}  {mode.zeta:9.6f}  "
                f"{mode.sigma:10.2f}")
        if known and i < len(truth.omega_n_rad_s):
            line += (f"   |  {truth.omega_n_rad_s[i] / (2 * math.pi):9.2f}  "
                     f"{truth.zeta[i]:9.6f}  {truth.sigma[i]:10.2f}")
        print(line, file=out)
    return 0
