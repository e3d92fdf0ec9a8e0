#!/usr/bin/env python3
"""Seed 001, Table 2: why our POEDM loses to our PPF, one candidate cause at a time.

Usage: ``scripts/reproduce_seed001_poedm_causes.py [--seeds 2]``.

The set-up is ``reproduce_seed001_table2.py``'s (the pipeline, Algorithm 1 deciding, 10 ms
blocks); the baseline is its ``paper`` POEDM (Table 3's ``t_c0``/``t_o0``, ``r2`` 1 V,
``delta_rls``, ``error_growth`` limit 3 with a 19.5 ms memory). Each row changes one thing:

* the identification input level ``r2`` (0.3 V, 0.1 V);
* the window ``t_o0`` (1 s, the supervisor's default);
* the estimator inside POEDM (the algebraic estimator; the paper's VFF-RLS on eq. 12, with the
  supervisor's ``lambda_min`` tied to the tracker's, ``poedm.check_identification_threshold``);
* the observer's thresholds (``error_growth_limit`` 2 and 5; the L_c memory of 200 ms that the
  default weight 0.05 gives with 10 ms blocks);
* the restart: the rig resumes the notch law bumplessly, with its history and integral at the
  current reference (the law's ``resume``, ``notch.resume``: ``u`` continues ``r1``). Rows
  ``set-aside resume`` patch the rig in this process only so that the law resumes as it was
  set aside when identification began, its integral and notch history ``t_o`` old (the rig
  before the bumpless switch back);
* the PPF's tuning: our PPF (``ppf.SEED001_DESIGN``, the search's optimum) against the same
  PPF with the slow PI of our fixed notch (k_p 0, k_i 20): the paper's PPF e_m is within 5-10 %
  of its NF's at every frequency, i.e. its PPF is about as slow as its NF.

Printed per row and frequency: e_m, e_m-cl and e_rms (eqs. 14-16) and where e_m-cl comes from:
its largest error before the change, between the change and the switch to identification
(``pre``), in the first 2 s after the switch back (``post``) and later (``settled``), each
with its own ``k*``. Also the ANF moved at the change (POEDM's ceiling) and PPF. PNG:
``runs/reproduce_seed001_table2/poedm_causes.png``. About 60-90 s with 2 seeds.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

import bootstrap  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402
import reproduce_seed001_table2 as t2  # noqa: E402

from nanopos_controller.contract import resume_as_set_aside  # noqa: E402
from nanopos_controller.laws import get_law  # noqa: E402
from nanopos_controller.poedm import VFF_LAMBDA_MIN  # noqa: E402
from nanopos_rig import sample_loop  # noqa: E402

FREQUENCIES_HZ = (1.0, 5.0, 10.0)
BASE = t2.VARIANTS["paper"]
CANDIDATES = {
    "baseline (paper's t_o0, r2 1 V)": BASE,
    "r2 0.3 V": dataclasses.replace(BASE, identification_std_v=0.3),
    "r2 0.1 V": dataclasses.replace(BASE, identification_std_v=0.1),
    "t_o0 1 s": dataclasses.replace(BASE, min_identification_s=1.0),
    "estimator algebraic": dataclasses.replace(BASE, estimator="algebraic"),
    "estimator vff_rls (eq. 12)": dataclasses.replace(BASE, estimator="vff_rls"),
    "L_c0 2": dataclasses.replace(BASE, error_growth_limit=2.0),
    "L_c0 5": dataclasses.replace(BASE, error_growth_limit=5.0),
    "L_c memory 200 ms": dataclasses.replace(BASE, observer_memory_s=0.195),
    "set-aside resume (before)": BASE,
    "r2 0.1 V, set-aside resume": dataclasses.replace(BASE, identification_std_v=0.1),
}
SET_ASIDE = {"set-aside resume (before)", "r2 0.1 V, set-aside resume"}
SLOW_PPF = dict(k_p=0.0, k_i=20.0)     # our NF's PI


_AS_SET_ASIDE = {name: dataclasses.replace(get_law(name), resume=resume_as_set_aside)
                 for name in ("notch", "anf")}


def _resuming_as_set_aside(name: str):
    """The rig's law lookup with the notch laws resuming as set aside (``contract``'s
    default) instead of bumplessly (one record per law: the rig hands a tuning over bumplessly
    only to the law it runs)."""
    return _AS_SET_ASIDE.get(name) or get_law(name)


def _run(label, frequency_hz, seed):
    variant = CANDIDATES[label]
    if label in SET_ASIDE:
        sample_loop.get_law = _resuming_as_set_aside
        try:
            return t2.run_table2("anf", frequency_hz, seed, variant)
        finally:
            sample_loop.get_law = get_law
    return t2.run_table2("anf", frequency_hz, seed, variant)


def _slow_ppf(frequency_hz, seed):
    mapping = t2.table2_mapping("ppf", frequency_hz, seed)
    rig = mapping["axes"]["x"]["rig"]
    design = dataclasses.replace(t2.ppf.SEED001_DESIGN, **SLOW_PPF)
    omega = 2.0 * math.pi * t2.BEFORE_HZ
    params = design.params(omega, omega, sample_time_s=t2.SAMPLE_TIME_S, u_min_v=-10.0,
                           u_max_v=10.0)
    rig["tuning"] = dict(zip(t2.ppf.PARAM_NAMES, map(float, params)))
    run = t2.run_stale(t2.scenario_from_mapping(mapping, "slow_ppf"), "/x")
    return t2.Record(run.reference, run.sensor_v, np.ones(run.sensor_v.size, bool))


@dataclasses.dataclass(frozen=True)
class Parts:
    before: float
    pre: float
    post: float
    settled: float


def parts(run: t2.Table2Run, frequency_hz: float) -> Parts:
    """Eq. 14's largest error (%) over each stretch of the closed-loop samples."""
    record = run.record
    period = int(round(1.0 / (frequency_hz * t2.SAMPLE_TIME_S)))
    n = record.sensor_v.size
    index = np.arange(n)
    change = int(round(t2.CHANGE_S / t2.SAMPLE_TIME_S))
    spans = run.identifications
    out = int(round(spans[0][0] / t2.SAMPLE_TIME_S)) if spans else n
    back = (int(round(spans[-1][1] / t2.SAMPLE_TIME_S))
            if spans and not math.isnan(spans[-1][1]) else n)
    settle = back + int(round(t2.SETTLED_S / t2.SAMPLE_TIME_S))
    span = float(np.ptp(record.reference_v))

    def largest(mask):
        return 100.0 * t2.eq14(record, period, mask)[1] / span if mask.any() else math.nan

    return Parts(largest(index < change), largest((index >= change) & (index < out)),
                 largest((index >= back) & (index < settle)), largest(index >= settle))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=2, help="noise seeds per cell (default 2)")
    args = parser.parse_args()
    started = time.time()
    seeds = range(args.seeds)
    print(f"Seed 001 Table 2, POEDM against PPF, one cause at a time ({args.seeds} seeds, "
          f"medians; {', '.join(f'{f:g}' for f in FREQUENCIES_HZ)} Hz; the pipeline, "
          "Algorithm 1 deciding)")
    print(f"VFF-RLS: the supervisor's lambda_min = the tracker's {VFF_LAMBDA_MIN:g}, so L_o0 = "
          f"{(1 + VFF_LAMBDA_MIN) / 2:g}")
    rows = {}
    reference = {}
    for f in FREQUENCIES_HZ:
        reference["PPF (ours, search optimum)", f] = [
            t2.tracking_errors(t2.run_table2("ppf", f, s).record, f) for s in seeds]
        reference["PPF with NF's PI (k_p 0, k_i 20)", f] = [
            t2.tracking_errors(_slow_ppf(f, s), f) for s in seeds]
        reference["NF", f] = [t2.tracking_errors(t2.run_table2("notch", f, s).record, f)
                              for s in seeds]
        reference["ANF moved at the change", f] = [
            t2.tracking_errors(t2.run_table2("truth", f, s).record, f) for s in seeds]
    for label in CANDIDATES:
        for f in FREQUENCIES_HZ:
            runs = [_run(label, f, s) for s in seeds]
            rows[label, f] = ([t2.tracking_errors(r.record, f) for r in runs],
                              [parts(r, f) for r in runs], runs)
        print(f"  ran {label} ({time.time() - started:.0f} s)", flush=True)

    med = t2.median
    print(f"\n{'law / POEDM candidate':34s} {'Hz':>3} | {'e_m':>6} {'e_m-cl':>6} {'e_rms':>6} | "
          f"{'before':>6} {'pre':>6} {'post':>6} {'settl.':>6} | t_c    t_o    notch  n_id")
    for (label, f), errors in reference.items():
        print(f"{label:34s} {f:3g} | {med(e.e_m for e in errors):6.1f} {'':6s} "
              f"{med(e.e_rms for e in errors):6.1f} |")
    for label in CANDIDATES:
        for f in FREQUENCIES_HZ:
            errors, pieces, runs = rows[label, f]
            spans = [r.identifications for r in runs]
            t_c = med(s[0][0] if s else math.nan for s in spans)
            t_o = med(s[0][1] - s[0][0] if s else math.nan for s in spans)
            centre = med(r.notch_hz[-1][1] if r.notch_hz else math.nan for r in runs)
            n_id = "/".join(str(len(s)) for s in spans)
            print(f"{label:34s} {f:3g} | {med(e.e_m for e in errors):6.1f} "
                  f"{med(e.e_m_cl for e in errors):6.1f} {med(e.e_rms for e in errors):6.1f} | "
                  f"{med(p.before for p in pieces):6.1f} {med(p.pre for p in pieces):6.1f} "
                  f"{med(p.post for p in pieces):6.1f} {med(p.settled for p in pieces):6.1f} | "
                  f"{t_c:5.2f}  {t_o:5.2f}  {centre:5.1f}  {n_id}")
    _plot(rows, reference)
    print(f"\n{time.time() - started:.0f} s")
    return 0


def _plot(rows, reference) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t2.OUT_DIR.mkdir(parents=True, exist_ok=True)
    labels = list(CANDIDATES)
    fig, axes = plt.subplots(1, len(FREQUENCIES_HZ), figsize=(13, 5.5), sharey=True)
    y = np.arange(len(labels))
    for ax, f in zip(axes, FREQUENCIES_HZ):
        pieces = {name: [t2.median(getattr(p, name) for p in rows[label, f][1])
                         for label in labels] for name in ("pre", "post", "settled")}
        for offset, (name, color) in zip((-0.25, 0.0, 0.25), (("pre", "tab:orange"),
                                                              ("post", "tab:red"),
                                                              ("settled", "tab:green"))):
            ax.barh(y + offset, pieces[name], height=0.25, color=color,
                    label={"pre": "change -> switch", "post": "2 s after the switch back",
                           "settled": "settled"}[name])
        for name, style in (("PPF (ours, search optimum)", "-"),
                            ("ANF moved at the change", "--"),
                            ("PPF with NF's PI (k_p 0, k_i 20)", ":")):
            ax.axvline(t2.median(e.e_m for e in reference[name, f]), color="k", ls=style,
                       lw=1.0, label=f"e_m of {name}")
        ax.set_xscale("log")
        ax.set_title(f"{f:g} Hz", fontsize=10)
        ax.set_xlabel("largest tracking error, % of 2 V (eq. 14)")
        ax.grid(alpha=0.3, axis="x")
    axes[0].set_yticks(y, labels, fontsize=8)
    axes[0].invert_yaxis()
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Seed 001: where POEDM's closed-loop error (e_m-cl) comes from, one cause at "
                 "a time (medians)", fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 0.95))
    path = t2.OUT_DIR / "poedm_causes.png"
    fig.savefig(path, dpi=95)
    plt.close(fig)
    print(f"wrote {path.relative_to(t2.ROOT)}")


if __name__ == "__main__":
    raise SystemExit(main())
