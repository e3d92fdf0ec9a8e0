"""The modal stage and payload events against analytic results."""
import math

import numpy as np
import pytest

from nanopos_plant.modal import ModalPlant, Mode, payload_scaled
from nanopos_plant.payload import SetModeEvent, make_event, resolve_events
from nanopos_plant.presets import load_plant, plant_from_spec

TWO_PI = 2 * math.pi


def test_table1_x_axis_preset():
    plant = load_plant("seed000_x")
    omega, zeta, sigma = plant.arrays()
    np.testing.assert_allclose(omega / TWO_PI, [716.2, 1294, 1578, 2325])
    np.testing.assert_allclose(zeta, [0.011, 0.0008, 0.0008, 0.0001])
    np.testing.assert_allclose(sigma, [3200, 250, 350, 800])
    assert plant.static_gain == pytest.approx(sum(s**2 / w**2 for w, s in zip(omega, sigma)))


def test_frequency_response_matches_state_space():
    plant = load_plant("seed000_y")
    a, b, c = plant.state_space()
    for f_hz in (10.0, 505.0, 1000.0, 2325.0):
        s = TWO_PI * 1j * f_hz
        expected = (c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b))[0, 0]
        assert plant.frequency_response(f_hz) == pytest.approx(expected, rel=1e-9)


def test_payload_keeps_static_gain_and_moves_frequency():
    mode = Mode(TWO_PI * 716.2, 0.011, 3200.0)
    loaded = payload_scaled(mode, 0.5)   # m / (m + dm) = 0.5: mass doubled
    assert loaded.omega_n_rad_s == pytest.approx(mode.omega_n_rad_s / math.sqrt(2))
    assert loaded.zeta == pytest.approx(mode.zeta / math.sqrt(2))
    assert loaded.static_gain == pytest.approx(mode.static_gain)


def test_payload_event_by_target_frequency():
    plant = load_plant("seed000_x")
    (event,) = resolve_events([make_event({"time_s": 0.1, "first_mode_frequency_hz": 505.0})],
                              plant)
    after = event.apply(plant)
    assert after.modes[0].omega_n_rad_s / TWO_PI == pytest.approx(505.0)
    assert after.modes[1:] == plant.modes[1:]
    assert after.static_gain == pytest.approx(plant.static_gain)


def test_set_mode_event_replaces_given_fields_only():
    plant = load_plant("seed000_x")
    after = SetModeEvent(0.0, 2, zeta=0.01).apply(plant)
    assert after.modes[1].zeta == 0.01
    assert after.modes[1].omega_n_rad_s == plant.modes[1].omega_n_rad_s


@pytest.mark.parametrize("spec, key", [
    ({"time_s": 0.1}, "added_mass_ratio"),
    ({"time_s": 0.1, "added_mass_ratio": -1.5}, "added_mass_ratio"),
    ({"time_s": 0.1, "added_mass_ratio": 0.5, "mass": 1}, "mass"),
    ({"added_mass_ratio": 0.5}, "time_s"),
    ({"time_s": 0.1, "kind": "teleport"}, "kind"),
    ({"time_s": float("nan"), "added_mass_ratio": 0.5}, "time_s"),
    ({"time_s": 0.1, "kind": "set_mode", "mode": 0}, "mode"),
])
def test_bad_events_name_the_key(spec, key):
    with pytest.raises(ValueError, match=key):
        make_event(spec)


@pytest.mark.parametrize("modes, key", [
    ([], "modes"),
    ([{"frequency_hz": -1, "zeta": 0.01, "sigma": 1}], "frequency_hz"),
    ([{"frequency_hz": 100, "zeta": 1.0, "sigma": 1}], "zeta"),
    ([{"frequency_hz": 100, "zeta": 0.01, "sigma": 0}], "sigma"),
    ([{"frequency_hz": 100, "zeta": 0.01}], "sigma"),
    ([{"frequency_hz": 100, "zeta": 0.01, "sigma": 1, "mass": 2}], "mass"),
])
def test_bad_modes_name_the_key(modes, key):
    with pytest.raises(ValueError, match=key):
        plant_from_spec(modes)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ValueError, match="seed000_x"):
        load_plant("no_such_stage")


def test_plant_needs_a_mode():
    with pytest.raises(ValueError):
        ModalPlant(())
