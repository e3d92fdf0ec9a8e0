"""Tests of nanopos_controller.pi2_analysis against closed forms and the seed 003 paper (Sec. 4)."""
import dataclasses
import math

import numpy as np
import pytest

from nanopos_controller import pi2_analysis

# Table 1 of seed 003.
ZETA, OMEGA0_RAD_S, BETA0 = 0.0139, 2 * math.pi * 781.0, 2.36e6
KI_STAR = 2 * ZETA * OMEGA0_RAD_S**3 / BETA0


@pytest.fixture(scope="module")
def analysis():
    return pi2_analysis.analyze(ZETA, OMEGA0_RAD_S, BETA0)


def paper_loop(cutoff_hz, k_i_ratio, k_ii=0.0, **extra):
    """A loop at one of the paper's stated (rounded) operating points, k_p = 0.1."""
    return pi2_analysis.Pi2Loop(ZETA, OMEGA0_RAD_S, BETA0, cutoff_hz, 0.1, k_i_ratio * KI_STAR,
                                k_ii, **extra)


def test_k_p_star_is_eq_12_and_the_routh_limit(analysis):
    ws = 2 * math.pi * 100e3
    # Routh on (s^2 + 2 z w0 s + w0^2)(s + ws) + beta0 k_p ws: a2 a1 > a0.
    a2, a1 = 2 * ZETA * OMEGA0_RAD_S + ws, OMEGA0_RAD_S**2 + 2 * ZETA * OMEGA0_RAD_S * ws
    expected = (a2 * a1 / ws - OMEGA0_RAD_S**2) / BETA0
    assert analysis.k_p_star == pytest.approx(expected, rel=1e-12)
    assert analysis.k_p_star == pytest.approx(36.33, abs=0.01)  # paper: "k_p <~ 35"
    p_loop = pi2_analysis.Pi2Loop(ZETA, OMEGA0_RAD_S, BETA0, None, analysis.k_p_star, 0.0,
                         sensor_cutoff_hz=100e3)
    below = dataclasses.replace(p_loop, k_p=0.999 * analysis.k_p_star)
    above = dataclasses.replace(p_loop, k_p=1.001 * analysis.k_p_star)
    abscissa = pi2_analysis.spectral_abscissa_rad_s
    assert abscissa(below) < 0 < abscissa(above)


def test_k_i_star_is_eq_13_and_the_routh_limit(analysis):
    assert analysis.k_i_star == pytest.approx(KI_STAR, rel=1e-12)
    assert analysis.k_i_star == pytest.approx(1391.96, abs=0.01)
    i_loop = pi2_analysis.Pi2Loop(ZETA, OMEGA0_RAD_S, BETA0, None, 0.0, KI_STAR)
    below = dataclasses.replace(i_loop, k_i=0.999 * KI_STAR)
    above = dataclasses.replace(i_loop, k_i=1.001 * KI_STAR)
    abscissa = pi2_analysis.spectral_abscissa_rad_s
    assert abscissa(below) < 0 < abscissa(above)


@pytest.mark.parametrize("k_ii", [0.0, 3e6])
def test_unfiltered_loop_poles_match_the_characteristic_polynomial(k_ii):
    k_p, k_i = 0.1, 5 * KI_STAR
    loop = pi2_analysis.Pi2Loop(ZETA, OMEGA0_RAD_S, BETA0, None, k_p, k_i, k_ii)
    # s^2 (s^2 + 2 z w0 s + w0^2) + beta0 (k_p s^2 + k_i s + k_ii), divided by s if k_ii = 0.
    poly = [1.0, 2 * ZETA * OMEGA0_RAD_S, OMEGA0_RAD_S**2 + BETA0 * k_p, BETA0 * k_i, BETA0 * k_ii]
    expected = np.sort_complex(np.roots(poly if k_ii else poly[:-1]))
    eigenvalues = np.sort_complex(np.linalg.eigvals(pi2_analysis.closed_loop_state_space(loop).a))
    np.testing.assert_allclose(eigenvalues, expected, rtol=1e-9)


def test_state_space_and_transfer_functions_agree():
    loop = paper_loop(850.0, 8.4, 5.7e6, sensor_cutoff_hz=100e3, delay_s=10e-6)
    ss = pi2_analysis.closed_loop_state_space(loop)
    assert ss.a.shape == (10, 10)  # 2 integrators, Padé, W_rc, stage, sensor, W_aa
    f = np.array([3.0, 170.0, 781.0, 5e3])
    wc = 2 * math.pi * 850.0
    waa = wc**2 / ((2j * math.pi * f) ** 2 + math.sqrt(2) * wc * 2j * math.pi * f + wc**2)
    from_ss = np.array([ss.c @ np.linalg.solve(2j * math.pi * x * np.eye(10) - ss.a, ss.b)
                        for x in f]) * waa
    np.testing.assert_allclose(from_ss, pi2_analysis.complementary_sensitivity(loop, f), rtol=1e-8)
    magnitude = np.abs(pi2_analysis.loop_gain(loop, f))
    phase = pi2_analysis.loop_phase_rad(loop, f)
    np.testing.assert_allclose(magnitude * np.exp(1j * phase), pi2_analysis.loop_gain(loop, f),
                               rtol=1e-9)


def test_optimal_cutoff_is_about_850_hz(analysis):
    assert analysis.optimal_cutoff_hz == pytest.approx(850.0, rel=0.01)
    assert analysis.optimal_spectral_abscissa_rad_s < 0
    probe = dataclasses.replace(analysis.pi_loop, k_i=KI_STAR)
    for factor in (0.95, 1.05):
        off = dataclasses.replace(probe, cutoff_hz=factor * analysis.optimal_cutoff_hz)
        assert pi2_analysis.spectral_abscissa_rad_s(off) > analysis.optimal_spectral_abscissa_rad_s
    at_nyquist = dataclasses.replace(probe, cutoff_hz=25e3)
    assert pi2_analysis.spectral_abscissa_rad_s(at_nyquist) > 0  # Fig. 2: unstable at f_n


def test_integral_margin_is_about_14_8_k_i_star(analysis):
    assert analysis.k_i_margin / KI_STAR == pytest.approx(14.8, abs=0.05)
    edge = dataclasses.replace(analysis.pi_loop, k_i=analysis.k_i_margin)
    assert abs(pi2_analysis.spectral_abscissa_rad_s(edge)) < 1e-6


def test_eq_14_optimum_depends_on_grid_spacing(analysis):
    assert analysis.k_i_optimal / KI_STAR == pytest.approx(7.47, abs=0.02)  # paper: 7.5
    linear = np.linspace(1.0, 25e3, 2000)
    k_i = pi2_analysis.optimal_integral_gain(analysis.pi_loop, k_i_max=analysis.k_i_margin,
                                    frequency_hz=linear)
    assert k_i / KI_STAR == pytest.approx(7.75, abs=0.02)


@pytest.mark.parametrize("cutoff_hz, k_i_ratio, k_ii, gm_db, pm_deg", [
    (850.0, 7.5, 0.0, 5.93, 57.2),
    (850.0, 8.4, 5.7e6, 4.36, 29.3),
    (25e3, 0.60, 1e5, 4.15, 44.5),
])
def test_margins_match_the_paper(cutoff_hz, k_i_ratio, k_ii, gm_db, pm_deg):
    result = pi2_analysis.margins(paper_loop(cutoff_hz, k_i_ratio, k_ii))
    assert result.stable
    assert result.gain_margin_db == pytest.approx(gm_db, abs=0.05)
    assert result.phase_margin_deg == pytest.approx(pm_deg, abs=0.2)


def test_margins_are_where_the_loop_meets_minus_one():
    loop = paper_loop(850.0, 8.4, 5.7e6)
    result = pi2_analysis.margins(loop)
    scale = 10 ** (result.gain_margin_db / 20)
    edge = dataclasses.replace(loop, k_p=scale * loop.k_p, k_i=scale * loop.k_i,
                               k_ii=scale * loop.k_ii)
    assert abs(pi2_analysis.spectral_abscissa_rad_s(edge)) < 1e-3
    gain = abs(pi2_analysis.loop_gain(loop, result.gain_crossover_hz))
    assert gain == pytest.approx(1.0, rel=1e-9)


def test_analysis_reports_its_own_loops(analysis):
    assert analysis.gain_margin_db == pytest.approx(5.93, abs=0.05)
    assert analysis.phase_margin_deg == pytest.approx(57.2, abs=0.2)
    assert analysis.pi2_margins.gain_margin_db == pytest.approx(4.36, abs=0.05)
    assert analysis.pi2_margins.phase_margin_deg == pytest.approx(29.3, abs=0.2)
    assert analysis.nominal_loop.cutoff_hz == pytest.approx(25e3)
    assert analysis.pi2_loop.k_ii == 5.7e6
    assert analysis.pi2_loop.k_i == pytest.approx(8.4 * KI_STAR)


def test_bandwidth_grows_more_than_tenfold(analysis):
    assert analysis.bandwidth_nominal_hz == pytest.approx(27.1, abs=0.5)
    assert analysis.bandwidth_optimal_hz == pytest.approx(810.0, abs=5.0)
    assert analysis.bandwidth_optimal_hz >= 10 * analysis.bandwidth_nominal_hz
    m = abs(pi2_analysis.complementary_sensitivity(analysis.nominal_loop,
                                                   analysis.bandwidth_nominal_hz))
    assert m == pytest.approx(1 / math.sqrt(2), rel=1e-9)


def test_readings_that_the_paper_rules_out():
    # k_p = 0.1 k_p* instead of 0.1 V/um moves the optimum far from 850 Hz (374 Hz).
    assert pi2_analysis.analyze(ZETA, OMEGA0_RAD_S, BETA0, k_p=3.633).optimal_cutoff_hz < 400
    # A half-sample ZOH delay costs more phase than the paper's 57.2 deg allows.
    delayed = pi2_analysis.margins(paper_loop(850.0, 7.5, delay_s=10e-6))
    assert delayed.phase_margin_deg < 57.2 - 0.5


@pytest.mark.parametrize("kwargs, message", [
    ({"zeta": 0.0}, "zeta"),
    ({"zeta": 1.0}, "zeta must be in (0, 1), got 1.0"),
    ({"zeta": float("nan")}, "zeta"),
    ({"omega0_rad_s": -1.0}, "omega0_rad_s must be a finite number > 0, got -1.0"),
    ({"beta0": float("inf")}, "beta0"),
    ({"sample_time_s": 0.0}, "sample_time_s"),
    ({"k_p": -0.1}, "k_p"),
    ({"sensor_cutoff_hz": True}, "sensor_cutoff_hz must be a finite number > 0, got True"),
    ({"pi2_k_ii": 0.0}, "pi2_k_ii"),
    ({"zoh_in_loop": 1}, "zoh_in_loop must be a bool"),
])
def test_bad_values_are_refused(kwargs, message):
    args = {"zeta": ZETA, "omega0_rad_s": OMEGA0_RAD_S, "beta0": BETA0, **kwargs}
    with pytest.raises(ValueError) as err:
        pi2_analysis.analyze(args.pop("zeta"), args.pop("omega0_rad_s"), args.pop("beta0"), **args)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_unknown_keywords_and_bad_loops_are_refused():
    with pytest.raises(TypeError):
        pi2_analysis.analyze(ZETA, OMEGA0_RAD_S, BETA0, sample_time=20e-6)
    with pytest.raises(ValueError, match="cutoff_hz"):
        paper_loop(-850.0, 1.0)
    with pytest.raises(ValueError, match="delay_s"):
        paper_loop(850.0, 1.0, delay_s=float("nan"))


def test_conditionally_stable_loop_reports_only_the_upward_gain_margin():
    # k_p > k_i / (2 zeta omega0) and a large k_ii: stable, but the phase starts below -180 deg,
    # so the phase crossover at |L| > 1 bounds a gain *reduction*; the upward margin is infinite.
    loop = pi2_analysis.Pi2Loop(ZETA, OMEGA0_RAD_S, BETA0, None, 2.0, 20.0, 3.85e6)
    assert pi2_analysis.margins(loop).stable
    assert pi2_analysis.margins(loop).gain_margin_db == math.inf

    def scaled(factor):
        return dataclasses.replace(loop, k_p=factor * loop.k_p, k_i=factor * loop.k_i,
                                   k_ii=factor * loop.k_ii)

    assert pi2_analysis.spectral_abscissa_rad_s(scaled(10.0)) < 0
    assert pi2_analysis.spectral_abscissa_rad_s(scaled(0.4)) > 0
