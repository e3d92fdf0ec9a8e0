"""The numbers the seed 000 reproduction scripts print (Fig. 6c and Table III)."""
import math
import pathlib
import sys

import pytest

SCRIPTS = pathlib.Path(__file__).resolve().parents[2] / "scripts"
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import reproduce_seed000_fig6c as fig6c  # noqa: E402
import reproduce_seed000_table3 as table3  # noqa: E402

from nanopos_plant.modal import ModalPlant  # noqa: E402


# --- Fig. 6c ------------------------------------------------------------------------------
def test_nominal_bandwidth_of_the_rig_loop():
    """Eq. 16's omega_d is 393.6 Hz; the discrete 4-mode loop has 395.6-395.8 Hz, the one-mode
    loop 393.2 Hz (docs/irc.md)."""
    assert fig6c.bandwidth_hz(fig6c.NOMINAL, fig6c.PRE_TUNED) == pytest.approx(395.7, abs=0.3)
    one_mode = ModalPlant((fig6c.NOMINAL.modes[0],))
    assert fig6c.bandwidth_hz(one_mode, fig6c.PRE_TUNED) == pytest.approx(393.2, abs=0.3)


def test_bandwidth_is_where_the_rig_loop_passes_half_power():
    """Swept sine through SampleLoop at the FRF's -3 dB frequency: gain 1/sqrt(2)."""
    bandwidth = fig6c.bandwidth_hz(fig6c.NOMINAL, fig6c.PRE_TUNED)
    gain = fig6c.sine_gain(fig6c.NOMINAL, fig6c.PRE_TUNED, bandwidth)
    assert gain == pytest.approx(2**-0.5, abs=2e-3)


def test_plus_minus_3db_criterion_is_ended_by_the_resonant_peak():
    plant = fig6c.loaded_plant(600.0)
    assert plant.modes[0].omega_n_rad_s == pytest.approx(2 * math.pi * 600.0)
    assert plant.modes[1:] == fig6c.NOMINAL.modes[1:]
    minus = fig6c.bandwidth_hz(plant, fig6c.PRE_TUNED)
    both = fig6c.bandwidth_hz(plant, fig6c.PRE_TUNED, "+-3dB")
    assert both < 0.7 * minus
    assert abs(fig6c.closed_loop_response(plant, fig6c.PRE_TUNED, both)[0]) == pytest.approx(
        2**0.5, rel=1e-6)


def test_pre_tuned_loop_goes_unstable_between_480_and_460_hz():
    assert fig6c.pre_tuned_stability_boundary_hz() == pytest.approx(463.8, abs=0.3)
    stable, unstable = fig6c.fig6c_point(480.0), fig6c.fig6c_point(460.0)
    assert stable.pre_stable and stable.pre_bandwidth_hz > 300.0
    assert not unstable.pre_stable and math.isnan(unstable.pre_bandwidth_hz)


@pytest.mark.parametrize("f1_hz", [fig6c.NOMINAL_F1_HZ, 460.0, 150.0])
def test_retuned_loop_is_stable_with_bandwidth_above_0_54_f1(f1_hz):
    point = fig6c.fig6c_point(f1_hz)
    assert point.meets_requirement
    assert point.check_accepted and point.check_margin > 0.17
    assert point.retuned_stable and point.retuned_margin > 0.17
    assert 0.54 <= point.retuned_ratio < 0.555
    assert abs(point.f1_error) < 2e-3
    assert point.estimate.n_estimates >= 5


# --- Table III ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cross_runs():
    return {case: table3.run_case(case, seed=0) for case in ("none", "up", "down")}


def test_cross_tuned_scenarios_read_cases_2_and_3():
    up = table3.cross_tuned_scenario("up", 0).rigs["/x"]
    down = table3.cross_tuned_scenario("down", 0).rigs["/x"]
    assert up.plant.modes[0].omega_n_rad_s == pytest.approx(2 * math.pi * 505.0)
    assert down.plant.modes[0].omega_n_rad_s == pytest.approx(2 * math.pi * 716.2)
    assert not up.events and not down.events
    k_d_x, k_d_y = up.tuning_values[0], down.tuning_values[0]   # X tuning on Y, and back
    assert k_d_x == pytest.approx(8724.0, rel=1e-3) and k_d_y != pytest.approx(k_d_x, rel=0.1)


@pytest.mark.parametrize("case", ["up", "down"])
def test_retuned_loop_beats_the_stale_one_on_every_index(cross_runs, case):
    run = cross_runs[case]
    for window in ("period", "record"):
        retuned, stale = run.indexes[("retuned", window)], run.indexes[("stale", window)]
        assert all(r < s / 3.0 for r, s in zip(retuned, stale)), (window, retuned, stale)
    assert run.first_retune_s < 0.01 and run.retunes >= 1


@pytest.mark.parametrize("case, omega_max, sigma_max", [("none", 0.01, 0.02),
                                                         ("up", 0.05, 0.05),
                                                         ("down", 0.05, 0.05)])
def test_first_estimate_errors(cross_runs, case, omega_max, sigma_max):
    omega_error, sigma_error, zeta_error = cross_runs[case].estimate_errors
    assert omega_error < omega_max and sigma_error < sigma_max
    assert math.isfinite(zeta_error)


def test_payload_event_reading_retunes_after_the_event():
    run = table3.run_case("up", seed=0, reading="payload")
    assert run.mismatch_s == pytest.approx(0.1)
    assert 0.0 < run.first_retune_s < 0.03
    assert run.indexes[("retuned", "period")][0] < run.indexes[("stale", "period")][0]


def test_mean_std_and_paper_numbers():
    assert table3.mean_std([1.0, 3.0]) == (2.0, 1.0)
    assert table3.PAPER_INDEXES[("stale", "up")] == (0.0016, 0.0058, 0.00008)
    assert table3.PAPER_ESTIMATOR["down"] == (30.51, 33.36, 150.0)
    with pytest.raises(ValueError):
        table3.run_case("none", 0, reading="payload")
