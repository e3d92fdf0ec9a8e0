"""PI + notch (seed 001, eq. 2): the kernel shared by ``notch`` and ``anf``, the discrete notch,
moving the centre, anti-windup, the rig's loop, and the ``anf``/``notch`` retuning decisions.
The law contract (kernel = linear model, default tuning, sample time, bumpless) is
``test_laws.py``."""
import math

import numpy as np
import pytest
from seed001_loop import SAMPLE_TIME_S, W40, W56, stage, steady_amplitude, swap_jump

from nanopos_controller import laws, notch
from nanopos_controller.retune import RULES, EstimateBounds, RigContext, decide
from nanopos_controller.stability import check_plant_loop
from nanopos_plant.daq import DaqChain
from nanopos_plant.reference import Step, Triangle
from nanopos_rig.sample_loop import SampleLoop

ANF = notch.SEED001_ANF_DESIGN
NF = notch.SEED001_NF_DESIGN
RIG = RigContext(sample_time_s=SAMPLE_TIME_S)
BOUNDS = EstimateBounds(min_frequency_hz=10.0)


def _params(design, centre_hz=56.0, **kwargs):
    return design.params(centre_hz, sample_time_s=SAMPLE_TIME_S, **kwargs)


def _best_shift_error(sensor_v, reference_v, max_shift):
    """Largest |y - r delayed| for the delay that makes it smallest (seed 001, eq. 16)."""
    n = reference_v.size
    return min(np.max(np.abs(sensor_v[max_shift:] - reference_v[max_shift - k:n - k]))
               for k in range(max_shift + 1))


def test_both_laws_run_the_same_kernel():
    assert laws.LAWS["notch"].step is laws.LAWS["anf"].step is notch.step
    assert laws.LAWS["notch"].param_names == laws.LAWS["anf"].param_names == notch.PARAM_NAMES
    params = _params(ANF)
    states = [np.zeros(notch.STATE_SIZE), np.zeros(notch.STATE_SIZE)]
    for k in range(200):
        r, y = math.sin(0.01 * k), 0.5 * math.sin(0.013 * k)
        outputs = [laws.control_step(laws.LAWS[s].law_id, params, state, r, y)
                   for s, state in zip(("notch", "anf"), states)]
        assert outputs[0] == outputs[1]


@pytest.mark.parametrize("depth", [0.0, 0.1])
def test_discrete_notch_has_the_continuous_depth_at_its_centre(depth):
    """Prewarped bilinear: |H| at omega_n is eq. 2's exactly; DC gain 1; zeros on the unit
    circle at omega_n T for eq. 2 itself."""
    zeta = 0.5
    b0, b1, b2, a1, a2 = notch.notch_coefficients(W56, zeta, depth, SAMPLE_TIME_S)

    def response(omega):
        z = np.exp(-1j * omega * SAMPLE_TIME_S)
        return (b0 + b1 * z + b2 * z * z) / (1.0 + a1 * z + a2 * z * z)

    assert abs(response(W56)) == pytest.approx(depth, abs=1e-12)
    assert response(0.0) == pytest.approx(1.0, abs=1e-12)
    if depth == 0.0:
        zeros = np.roots([b0, b1, b2])
        np.testing.assert_allclose(np.abs(zeros), 1.0, atol=1e-12)
        assert np.max(np.abs(np.angle(zeros))) == pytest.approx(W56 * SAMPLE_TIME_S, rel=1e-12)
    for omega in (0.5 * W56, 2.0 * W56):  # elsewhere it is eq. 2 to the bilinear's warping
        s = 1j * omega
        continuous = (s * s + 2 * depth * zeta * W56 * s + W56**2) \
            / (s * s + 2 * zeta * W56 * s + W56**2)
        assert abs(response(omega) - continuous) < 1e-3


@pytest.mark.parametrize("kwargs, name", [
    (dict(centre_hz=6000.0), "notch_omega_rad_s"), (dict(centre_hz=-1.0), "centre_hz"),
    (dict(notch_zeta=0.0), "notch_zeta"), (dict(notch_depth=1.5), "notch_depth"),
    (dict(k_i=-1.0), "k_i"), (dict(k_p=math.nan), "k_p"),
    (dict(u_min_v=1.0, u_max_v=-1.0), "u_min_v"), (dict(sample_time_s=0.0), "sample_time_s"),
])
def test_notch_params_refuse_invalid_values(kwargs, name):
    values = dict(centre_hz=56.0, k_p=0.1, k_i=20.0, notch_zeta=0.7, sample_time_s=SAMPLE_TIME_S)
    values.update(kwargs)
    with pytest.raises(ValueError, match=name):
        notch.notch_params(values.pop("centre_hz"), **values)


def test_linear_model_refuses_a_centre_past_nyquist():
    beyond = _params(ANF).copy()
    beyond[2] = 2 * math.pi * 6000.0
    with pytest.raises(ValueError, match="Nyquist"):
        notch.linear_model(beyond, SAMPLE_TIME_S)


@pytest.mark.parametrize("scheme, design, bound_v", [("anf", ANF, 0.04), ("notch", NF, 0.2)])
def test_rig_tracks_a_triangle_on_the_seed001stage(scheme, design, bound_v):
    """1 Hz, 2 V peak to peak: within 2 % (ANF) and 10 % (the fixed notch's low-gain PI; the
    paper's NF: 5.8 %) of the range once the delay is removed."""
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Triangle(1.0, 1.0), scheme=scheme,
                      tuning=_params(design))
    block = loop.run_block(30000)  # 3 s
    late = slice(10000, None)
    error = _best_shift_error(block.sensor_v[late], block.reference[late], 400)
    print(f"{scheme}: largest error after the best delay {error:.4f} V of 2 V")
    assert error < bound_v


def test_the_notch_at_the_resonance_damps_it():
    """Closed loop around the 56 Hz stage, a low-gain PI that is stable on its own: the
    response to a reference near f1 peaks without the notch and is cut with it."""
    gains = dict(k_p=0.0, k_i=5.0, notch_zeta=0.7, sample_time_s=SAMPLE_TIME_S)
    with_notch = notch.notch_params(56.0, notch_depth=0.0, **gains)
    without = notch.notch_params(56.0, notch_depth=1.0, **gains)
    for frequency_hz in (53.0, 56.0, 59.0):
        peaked = steady_amplitude("notch", without, frequency_hz) / 0.1
        notched = steady_amplitude("notch", with_notch, frequency_hz) / 0.1
        print(f"{frequency_hz} Hz: |y/r| {peaked:.3f} without the notch, {notched:.3f} with it")
        assert notched < 0.3 * peaked
    # the resonance shows through the PI
    assert steady_amplitude("notch", without, 56.0) / 0.1 > 1.0


def test_moving_the_centre_is_bumpless():
    jump, typical = swap_jump("anf", _params(ANF, 56.0), _params(ANF, 40.0))
    print(f"centre 56 -> 40 Hz: jump {jump:.2e} V, typical per-sample change {typical:.2e} V")
    assert jump < 2.0 * typical


def test_anti_windup_holds_the_integral_and_leaves_saturation_soon():
    params = _params(ANF, u_min_v=-0.3, u_max_v=0.3)
    state = np.zeros(notch.STATE_SIZE)
    for _ in range(5000):  # the stage stuck at 0 while 0.2 V is asked for
        u = notch.step(params, state, 0.2, 0.0)
    assert u == 0.3
    # unchecked, k_i times the integral (0.1 V s) would be far beyond the range
    assert ANF.k_p * 0.2 + ANF.k_i * state[0] < 0.5
    outputs = np.array([notch.step(params, state, 0.0, 0.1) for _ in range(1000)])
    # within 30 ms of the error reversing; unwinding 0.1 V s at 0.1 V would take 1 s
    assert 0 < np.argmax(outputs < 0.3) < 300


def test_anti_windup_in_the_rig():
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Step(0.6), scheme="anf",
                      tuning=_params(ANF, u_min_v=-0.3, u_max_v=0.3))
    loop.run_block(5000)
    held = loop.controller_state[0]
    later = loop.run_block(5000)
    assert loop.controller_state[0] == held
    assert np.all(np.abs(later.actuator_v - 0.3) < 1e-3)


def test_anf_decide_accepts_a_sane_estimate_with_the_notch_on_it():
    decision = decide("anf", W40, 0.01, W40, rig=RIG, bounds=BOUNDS)
    assert decision.accepted and decision.modulus_margin >= 0.1
    values = dict(zip(decision.names, decision.values))
    assert decision.names == notch.PARAM_NAMES
    assert values["notch_omega_rad_s"] == pytest.approx(W40)
    assert (values["k_p"], values["k_i"], values["notch_zeta"]) == (ANF.k_p, ANF.k_i,
                                                                   ANF.notch_zeta)


@pytest.mark.parametrize("omega, zeta, sigma, bounds, why", [
    (math.nan, 0.01, W40, BOUNDS, "not finite"),
    (W40, 0.01, math.inf, BOUNDS, "not finite"),
    (W40, 0.01, W40, EstimateBounds(), "f1"),  # the default floor of 50 Hz is seed 000's
    (2 * math.pi * 2000.0, 0.01, 2 * math.pi * 2000.0, EstimateBounds(max_frequency_hz=1000.0),
     "f1"),
    (W40, 0.5, W40, BOUNDS, "zeta"),
])
def test_anf_decide_refuses_invalid_and_out_of_bounds_estimates(omega, zeta, sigma, bounds, why):
    decision = decide("anf", omega, zeta, sigma, rig=RIG, bounds=bounds)
    assert not decision.accepted and why in decision.reason


def test_anf_decide_refuses_an_estimate_whose_loop_is_unstable():
    """Gains fixed by design: a stage estimated 50 times stiffer in gain cannot take them."""
    decision = decide("anf", W40, 0.01, math.sqrt(50.0) * W40, rig=RIG, bounds=BOUNDS)
    assert not decision.accepted and "unstable" in decision.reason


def test_the_fixed_notch_is_never_retuned():
    decision = decide("notch", W40, 0.01, W40, rig=RIG, bounds=BOUNDS)
    assert not decision.accepted and "fixed notch" in decision.reason and not decision.values
    # its rule is the design for the mode it is given: an initial tuning (scenario tune_for)
    np.testing.assert_array_equal(RULES["notch"](W56, 0.01, W56, RIG), _params(NF, 56.0))


def test_the_check_sees_why_the_notch_must_follow_the_resonance():
    """The ANF design with its notch left at 56 Hz is unstable once f1 is 40 Hz; the fixed
    notch's low-gain design is not (what it was chosen for)."""
    chain = dict(sample_time_s=SAMPLE_TIME_S)
    stale = check_plant_loop("anf", _params(ANF, 56.0), stage(W40), DaqChain(), **chain)
    moved = check_plant_loop("anf", _params(ANF, 40.0), stage(W40), DaqChain(), **chain)
    fixed = check_plant_loop("notch", _params(NF, 56.0), stage(W40), DaqChain(), **chain)
    assert not stale.stable and "unstable" in stale.reason
    assert moved.stable and fixed.stable
