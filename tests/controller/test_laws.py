"""The law contract (``docs/laws.md``), checked for every law of the registry: the kernel is its
linear model, the default tuning, the sample time, the bumpless hand-over (kernel and rig), the
tuning rule, and that the registry, the stability models, the rules and the units cover the same
laws. Each law's own physics sits in its own test file."""
import dataclasses
import math

import numpy as np
import pytest

from nanopos_controller import irc, laws, notch, pi2_law, ppf, stability
from nanopos_controller.contract import keep_state
from nanopos_controller.retune import FIXED_SCHEMES, RULES, RigContext
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.modal import ModalPlant
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Triangle
from nanopos_rig.sample_loop import SampleLoop

IDS = {"open_loop": 0, "irc": 1, "notch": 2, "anf": 3, "ppf": 4, "pi2": 5}  # recordings hold them

# the laws' stages and sample times: seed 000 (X axis, 30 kHz), 001 (56 Hz, 10 kHz), 003 (50 kHz)
T_000, T_001, T_003 = 1.0 / 30e3, 1e-4, 20e-6
X_AXIS = load_plant("seed000_x")
X_MODE = X_AXIS.modes[0]
W56, W40 = 2 * math.pi * 56.0, 2 * math.pi * 40.0
STAGE_001 = ModalPlant.from_arrays([W56], [0.01], [W56])
STAGE_003 = load_plant("seed003_stage")
MODE_003 = STAGE_003.modes[0]
CUTOFF_003_HZ = 849.8  # the Sec. 4.4 optimum
K_D_003 = MODE_003.sigma**2 / MODE_003.omega_n_rad_s**2
WIDE = dict(u_min_v=-1e6, u_max_v=1e6)  # a range the tests never reach: the law stays linear


def _irc(sigma_ratio=1.0, **kwargs):
    return irc.tune_irc(X_MODE.omega_n_rad_s, X_MODE.zeta, sigma_ratio * X_MODE.sigma) \
        .params(T_000, **kwargs)


def _anf(centre_hz=56.0, **changes):
    design = dataclasses.replace(notch.SEED001_ANF_DESIGN, **changes)
    return design.params(centre_hz, sample_time_s=T_001)


def _ppf(omega_rad_s=W56, **changes):
    design = dataclasses.replace(ppf.SEED001_DESIGN, **changes)
    return design.params(omega_rad_s, omega_rad_s, sample_time_s=T_001)


def _pi2_loop(**changes):
    loop = pi2_law.pi2_loop_for(MODE_003.omega_n_rad_s, MODE_003.zeta, MODE_003.sigma,
                                cutoff_hz=CUTOFF_003_HZ, sample_time_s=T_003)
    return dataclasses.replace(loop, **changes)


def _pi2(loop, **kwargs):
    kwargs = {"u_min_v": -15.0, "u_max_v": 15.0, "beta_k_v": 2.0, **kwargs}
    return pi2_law.params_from_loop(loop, sample_time_s=T_003, **kwargs)


# --- the kernel is its linear model ----------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class ModelCase:
    """A tuning the law runs unsaturated on ``inputs`` (rows ``r, y``) from rest; ``kept``
    indexes the kernel's state that is the model's state (None: all of it)."""

    scheme: str
    params: np.ndarray
    sample_time_s: float
    inputs: np.ndarray
    kept: tuple[int, ...] | None = None
    tol: float = 1e-9


def _random_inputs(seed, n):
    return np.random.default_rng(seed).standard_normal((n, 2))


def _pi2_inputs(n=3000):
    """A 50 Hz triangle with noise from ``r_0 = 0`` (the model is the kernel from rest)."""
    rng = np.random.default_rng(3)
    reference = Triangle(1.0, 50.0).evaluate(np.arange(n) * T_003) + 1e-3 * rng.standard_normal(n)
    reference[0] = 0.0
    return np.column_stack([reference, reference + 0.05 * rng.standard_normal(n)])


def _pi2_model_case(gains, feedforward):
    params = _pi2(_pi2_loop(**gains), u_min_v=-1e6, u_max_v=1e6, beta_k_v=1e6,
                  estimate_k_d=False)
    params[pi2_law.PARAM_NAMES.index("feedforward")] = float(feedforward)
    kept = tuple(pi2_law.STATE_NAMES.index(name) for name in (
        "int_error_v_s", "int2_error_v_s2", "rho_v", "rho_rate_v_s", "r_prev_v", "r_prev2_v"))
    return ModelCase("pi2", params, T_003, _pi2_inputs(), kept)


_NOTCH_EXACT = dict(k_p=0.8, k_i=200.0, notch_zeta=0.7, notch_depth=0.05, sample_time_s=T_001,
                    **WIDE)
MODEL_CASES = {
    "open_loop": lambda: ModelCase("open_loop", np.array([1.7]), T_000, _random_inputs(0, 200)),
    "irc": lambda: ModelCase("irc", _irc(**WIDE), T_000, _random_inputs(1, 500), tol=1e-12),
    "notch": lambda: ModelCase("notch", notch.notch_params(56.0, **_NOTCH_EXACT), T_001,
                               _random_inputs(3, 2000)),
    "anf": lambda: ModelCase("anf", notch.notch_params(56.0, **_NOTCH_EXACT), T_001,
                             _random_inputs(3, 2000)),
    "ppf": lambda: ModelCase("ppf", ppf.ppf_params(56.0, ppf_zeta=0.6, ppf_gain=0.7, k_p=0.3,
                                                   k_i=80.0, sample_time_s=T_001, **WIDE),
                             T_001, _random_inputs(4, 2000)),
    "pi2": lambda: _pi2_model_case({}, True),
    "pi2/no_ff": lambda: _pi2_model_case({}, False),
    "pi2/pi": lambda: _pi2_model_case({"k_ii": 0.0}, True),
    "pi2/pi/no_ff": lambda: _pi2_model_case({"k_ii": 0.0}, False),
    "pi2/p": lambda: _pi2_model_case({"k_i": 0.0, "k_ii": 0.0}, True),
    "pi2/p/no_ff": lambda: _pi2_model_case({"k_i": 0.0, "k_ii": 0.0}, False),
}


@pytest.mark.parametrize("case", MODEL_CASES)
def test_kernel_is_its_linear_model(case):
    """``control_step`` (the rig's compiled dispatch) steps as ``linear_model`` predicts."""
    case = MODEL_CASES[case]()
    law = laws.get_law(case.scheme)
    a, b, c, d = law.linear_model(case.params, case.sample_time_s)
    state, x = np.zeros(law.state_size), np.zeros(a.shape[0])
    kept = slice(None) if case.kept is None else list(case.kept)
    for r, y in case.inputs:
        u = laws.control_step(law.law_id, case.params, state, r, y)
        assert u == pytest.approx(c @ x + d @ [r, y], rel=case.tol, abs=case.tol)
        x = a @ x + b @ [r, y]
        np.testing.assert_allclose(state[kept], x, rtol=case.tol, atol=case.tol)


def test_every_law_has_a_model_case():
    assert {case.split("/")[0] for case in MODEL_CASES} == set(laws.LAWS)


# --- default tuning and sample time ----------------------------------------------------------

@pytest.mark.parametrize("scheme", laws.LAWS)
def test_default_params_switch_the_feedback_off(scheme):
    """The default tuning is the law at rest with no feedback: ``u`` holds 0 (open loop:
    ``u = r``)."""
    law = laws.get_law(scheme)
    params = law.default_params()
    assert params.shape == (len(law.param_names),) and np.all(np.isfinite(params))
    state = np.zeros(law.state_size)
    outputs = [laws.control_step(law.law_id, params, state, 1.0, 0.3) for _ in range(10)]
    assert outputs == [1.0 if scheme == "open_loop" else 0.0] * 10


@pytest.mark.parametrize("scheme", laws.LAWS)
def test_a_tuning_for_another_sample_time_is_refused(scheme):
    """A tuning carries the sample time it was made for; the model and the stability check
    refuse it at another."""
    case = MODEL_CASES[scheme]()
    law = laws.get_law(scheme)
    other_s = 1.5 * case.sample_time_s
    if "sample_time_s" not in law.param_names:  # open loop: nothing to discretise
        law.linear_model(case.params, other_s)
        return
    with pytest.raises(ValueError, match="sample_time_s"):
        law.linear_model(case.params, other_s)
    verdict = stability.check_closed_loop(scheme, case.params, W56, 0.01, W56,
                                          sample_time_s=other_s)
    assert not verdict.stable and "sample_time_s" in verdict.reason


# --- bumpless hand-over ----------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SwapCase:
    """A swap ``old -> new`` after the kernel alone ran ``warm_up`` (rows ``r, y``) under
    ``old``: the next output for ``(r, y)`` is the old law's within ``tol``, and more than
    ``teeth`` away without the hand-over."""

    scheme: str
    old: np.ndarray
    new: np.ndarray
    warm_up: np.ndarray
    r: float
    y: float
    tol: float = 1e-12
    teeth: float = 1e-3


def _held(r, y, n):
    return np.tile([r, y], (n, 1))


def _pi2_swap_case():
    """Mid-flank of a 5 Hz triangle with 0.5 nm of error at 50 Hz (``∫∫ε`` about 0.5 V), a
    feed-forward 10 % short; the feed-forward changes too. Equal up to what the newest sample
    adds differently, ``(k_p' - k_p) Δε`` and the feed-forward difference's change, against
    about 4e-3 V per sample of the flank."""
    loop = _pi2_loop()
    old = _pi2(loop, k_d_initial=K_D_003 / 0.9, estimate_k_d=False)
    new = _pi2(dataclasses.replace(loop, k_p=0.2, k_i=0.5 * loop.k_i, k_ii=0.7 * loop.k_ii),
               k_d_initial=K_D_003 / 0.9, estimate_k_d=False)
    new[pi2_law.PARAM_NAMES.index("reconstruction_cutoff_rad_s")] *= 0.8
    time_s = np.arange(3001) * T_003
    reference = Triangle(1.0, 5.0).evaluate(time_s)
    rho = pi2_law.filtered_reference(reference, 2 * math.pi * CUTOFF_003_HZ, T_003)
    measured = rho + 5e-4 * np.sin(2 * np.pi * 50.0 * time_s)
    inputs = np.column_stack([reference, measured])
    return SwapCase("pi2", old, new, inputs[:-1], *inputs[-1], tol=1e-5, teeth=0.05)


# an error of 0.01 V for 0.3 s (the integral ramps), then none (u settles where it left it)
_SEED001_WARM_UP = np.vstack([_held(0.21, 0.2, 3000), _held(0.2, 0.2, 3000)])
SWAP_CASES = {
    # sigma 10 % low: k_d, d and k_t all move; at equilibrium the damping input is 0
    "irc": lambda: SwapCase("irc", _irc(), _irc(0.9), _held(0.2, 0.2, 2000), 0.2, 0.2),
    "notch": lambda: SwapCase("notch", _anf(), _anf(45.0, k_i=50.0), _SEED001_WARM_UP, 0.2, 0.2),
    "anf": lambda: SwapCase("anf", _anf(), _anf(45.0, k_i=50.0), _SEED001_WARM_UP, 0.2, 0.2),
    "ppf": lambda: SwapCase("ppf", _ppf(), _ppf(W40, k_p=0.7, k_i=60.0, gain_ratio=0.45),
                            _SEED001_WARM_UP, 0.2, 0.2),
    "pi2": _pi2_swap_case,
}


@pytest.mark.parametrize("scheme", laws.LAWS)
def test_bumpless_continues_the_output(scheme):
    law = laws.get_law(scheme)
    if law.state_size == 0:  # nothing to hand over: a new tuning acts at once
        assert law.bumpless is keep_state
        return
    case = SWAP_CASES[scheme]()
    state = np.zeros(law.state_size)
    for r, y in case.warm_up:
        law.step(case.old, state, r, y)
    expected = law.step(case.old, state.copy(), case.r, case.y)
    before = state.copy()
    handed_over = law.bumpless(case.old, case.new, state)
    assert np.array_equal(state, before)  # the old state is left alone
    assert handed_over.shape == (law.state_size,)
    assert law.step(case.new, handed_over, case.r, case.y) == pytest.approx(expected,
                                                                             abs=case.tol)
    # the check has teeth: the same swap keeping the state moves u
    assert abs(law.step(case.new, state.copy(), case.r, case.y) - expected) > case.teeth


@dataclasses.dataclass(frozen=True)
class RigSwap:
    """A swap in the rig after ``before_samples`` on ``reference``; the jump is below twice
    the typical per-sample change, and above ``teeth`` times it without the hand-over."""

    scheme: str
    plant: ModalPlant
    daq: DaqChain
    sample_time_s: float
    reference: Triangle
    old: np.ndarray
    new: np.ndarray
    before_samples: int
    teeth: float = 5.0


def _pi2_rig_swap():
    """A feed-forward 10 % short, so that the integrals carry about 0.5 V; mid-flank."""
    loop = _pi2_loop()
    daq = DaqChain(dac=Converter(bits=16, min_v=-15.0, max_v=15.0),
                   reconstruction_cutoff_hz=CUTOFF_003_HZ, anti_aliasing_cutoff_hz=CUTOFF_003_HZ)
    old = _pi2(loop, k_d_initial=K_D_003 / 0.9, estimate_k_d=False)
    new = _pi2(dataclasses.replace(loop, k_p=0.2, k_i=0.5 * loop.k_i, k_ii=0.7 * loop.k_ii),
               k_d_initial=K_D_003 / 0.9, estimate_k_d=False)
    return RigSwap("pi2", STAGE_003, daq, T_003, Triangle(1.0, 5.0), old, new, 6250, teeth=10.0)


def _seed001_rig_swap(scheme, old, new):
    return RigSwap(scheme, STAGE_001, DaqChain(), T_001, Triangle(1.0, 5.0), old, new, 5300)


_ANF_GAINS = dict(k_p=0.5 * notch.SEED001_ANF_DESIGN.k_p + 0.1,
                  k_i=0.6 * notch.SEED001_ANF_DESIGN.k_i)
_PPF_GAINS = dict(k_p=0.5 * ppf.SEED001_DESIGN.k_p + 0.1, k_i=1.5 * ppf.SEED001_DESIGN.k_i,
                  gain_ratio=0.5 * ppf.SEED001_DESIGN.gain_ratio)
RIG_SWAPS = {
    # an estimate with sigma 20 % low: k_d rises by 56 %, d and k_t fall by 36 %
    "irc/1mode": lambda: RigSwap("irc", ModalPlant((X_MODE,)), DaqChain(), T_000,
                                 Triangle(0.2, 35.0), _irc(), _irc(0.8), 1200),
    "irc/4mode": lambda: RigSwap("irc", X_AXIS, DaqChain(), T_000, Triangle(0.2, 35.0), _irc(),
                                 _irc(0.8), 1200),
    "notch": lambda: _seed001_rig_swap("notch", _anf(), _anf(50.0, **_ANF_GAINS)),
    "anf": lambda: _seed001_rig_swap("anf", _anf(), _anf(50.0, **_ANF_GAINS)),
    "ppf": lambda: _seed001_rig_swap("ppf", _ppf(), _ppf(W40, **_PPF_GAINS)),
    "pi2": _pi2_rig_swap,
}


def _rig_jump(case: RigSwap):
    """|du| at the swap and the median per-sample change over the 300 samples before it."""
    loop = SampleLoop(case.plant, case.daq, case.sample_time_s, case.reference,
                      scheme=case.scheme, tuning=case.old)
    before = loop.run_block(case.before_samples).actuator_v
    loop.request_tuning(case.scheme, case.new)
    after = loop.run_block(30).actuator_v
    return abs(after[0] - before[-1]), np.median(np.abs(np.diff(before[-300:])))


@pytest.mark.parametrize("swap", RIG_SWAPS)
def test_rig_retuning_is_bumpless(swap, monkeypatch):
    case = RIG_SWAPS[swap]()
    jump, typical = _rig_jump(case)
    print(f"{swap}: jump {jump:.2e} V, typical per-sample change {typical:.2e} V")
    assert jump < 2.0 * typical
    naive = dataclasses.replace(laws.LAWS[case.scheme], bumpless=keep_state)
    monkeypatch.setitem(laws.LAWS, case.scheme, naive)
    naive_jump, _ = _rig_jump(case)
    print(f"{swap}: with the state kept as it was: jump {naive_jump:.2e} V")
    assert naive_jump > case.teeth * typical


def test_every_law_with_state_has_swap_cases():
    with_state = {name for name, law in laws.LAWS.items() if law.state_size}
    assert set(SWAP_CASES) == with_state
    assert {swap.split("/")[0] for swap in RIG_SWAPS} == with_state


# --- tuning rules ----------------------------------------------------------------------------

RULE_CASES = {
    "irc": (X_MODE.omega_n_rad_s, X_MODE.zeta, X_MODE.sigma, RigContext(sample_time_s=T_000)),
    "notch": (W56, 0.01, W56, RigContext(sample_time_s=T_001)),
    "anf": (W56, 0.01, W56, RigContext(sample_time_s=T_001)),
    "ppf": (W56, 0.01, W56, RigContext(sample_time_s=T_001)),
    "pi2": (MODE_003.omega_n_rad_s, MODE_003.zeta, MODE_003.sigma,
            RigContext(sample_time_s=T_003, reconstruction_cutoff_hz=CUTOFF_003_HZ,
                       anti_aliasing_cutoff_hz=CUTOFF_003_HZ)),
}


@pytest.mark.parametrize("scheme", RULE_CASES)
def test_the_rule_gives_a_tuning_the_law_runs(scheme):
    *estimate, rig = RULE_CASES[scheme]
    law = laws.get_law(scheme)
    params = law.tuning_rule(*estimate, rig)
    assert params.shape == (len(law.param_names),) and np.all(np.isfinite(params))
    law.linear_model(params, rig.sample_time_s)  # the tuning is one its model accepts
    values = dict(zip(law.param_names, params))
    assert (values["u_min_v"], values["u_max_v"]) == (rig.dac_min_v, rig.dac_max_v)
    assert values["sample_time_s"] == rig.sample_time_s


# --- the registry ----------------------------------------------------------------------------

def test_names_and_ids_are_those_the_recordings_carry():
    assert {name: law.law_id for name, law in laws.LAWS.items()} == IDS
    assert all(law.name == name for name, law in laws.LAWS.items())


def test_registry_models_rules_and_units_cover_the_same_laws():
    assert set(stability.CONTROLLER_MODELS) == set(laws.LAWS)
    assert all(stability.CONTROLLER_MODELS[name] is law.linear_model
               for name, law in laws.LAWS.items())
    # every law has a rule but open loop, which is never tuned from an estimate
    assert set(RULES) == set(laws.LAWS) - {"open_loop"} == set(RULE_CASES)
    assert all(RULES[name] is laws.LAWS[name].tuning_rule for name in RULES)
    assert set(FIXED_SCHEMES) == {"notch"} and set(FIXED_SCHEMES) <= set(RULES)
    for name, law in laws.LAWS.items():
        units = laws.gain_units(name)
        assert list(units) == list(law.param_names) and all(units.values())


def test_a_parameter_name_has_one_unit_in_every_law():
    everything = laws.gain_units()
    for law in laws.LAWS.values():
        assert law.units.items() <= everything.items(), law.name
    assert everything["k_ff"] == "V/V" and everything["k_d"] == everything["k_t"] == "1/s"


def test_an_unknown_law_id_gives_nan_and_an_unknown_name_an_error():
    assert math.isnan(laws.control_step(len(IDS) + 3, np.ones(1), np.zeros(0), 1.0, 0.0))
    with pytest.raises(ValueError, match="scheme must be one of"):
        laws.get_law("lqg")



@pytest.mark.parametrize("scheme", laws.LAWS)
def test_resume_after_identification(scheme):
    """A law that resumes bumplessly continues the drive it is given with no error (the notch
    laws, POEDM's); every other resumes as it was set aside. Neither modifies the state."""
    law = laws.get_law(scheme)
    case = SWAP_CASES[scheme]() if law.state_size else None
    params = case.old if case is not None else law.default_params()
    state = np.zeros(law.state_size)
    for r, y in (case.warm_up if case is not None else ()):
        law.step(params, state, r, y)
    before = state.copy()
    resumed = law.resume(params, state, 0.37)
    assert np.array_equal(state, before) and resumed.shape == (law.state_size,)
    if scheme in ("notch", "anf"):
        outputs = [law.step(params, resumed, 0.37, 0.37) for _ in range(3)]
        assert outputs == pytest.approx([0.37] * 3, abs=1e-9)
    else:
        assert np.array_equal(resumed, before)


@pytest.mark.parametrize("names, values, why", [
    (("k_d", "d", "k_t", "sample_time_s", "u_min_v", "u_max_v", "k_d"),
     (1.0, -1.0, 1.0, 3e-5, -10.0, 10.0, 2.0), "once"),                     # a name twice
    (("k_d", "d", "k_t", "sample_time_s", "u_min_v", "u_max_v"),
     (1.0, -1.0, 1.0, 3e-5, -10.0, 10.0, 99.0), "7 values"),                # a value too many
    (("k_d", "d", "k_t", "sample_time_s", "u_min_v"), (1.0, -1.0, 1.0, 3e-5, -10.0),
     "missing"),
    (("k_d", "d", "k_t", "sample_time_s", "u_min_v", "gain"),
     (1.0, -1.0, 1.0, 3e-5, -10.0, 10.0), "unknown"),
])
def test_a_tuning_must_pair_each_name_with_one_value(names, values, why):
    with pytest.raises(ValueError, match=why) as err:
        laws.get_law("irc").params_from(names, values)
    assert "\n" not in str(err.value)


def test_a_tuning_in_any_order_is_the_laws_vector():
    law = laws.get_law("irc")
    given = dict(zip(law.param_names, (1.0, -1.0, 2.0, 3e-5, -10.0, 10.0)))
    names = tuple(reversed(law.param_names))
    assert law.params_from(names, [given[n] for n in names]).tolist() == list(given.values())
