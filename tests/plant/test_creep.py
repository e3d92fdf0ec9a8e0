"""The linear creep operator: growth per decade of time after a step, as configured."""
import numpy as np
import pytest

from nanopos_plant.creep import Creep, run_creep


@pytest.mark.parametrize("per_decade", [0.01, 0.03, 0.05])
def test_a_held_step_creeps_by_the_configured_amount_per_decade(per_decade):
    creep = Creep(per_decade=per_decade, first_time_constant_s=0.1, decades=4)
    sample_time_s = 1e-3
    out = run_creep(creep, np.ones(int(30.0 / sample_time_s)), sample_time_s)
    at = {t: out[int(round(t / sample_time_s))] for t in (0.01, 1.0, 10.0)}
    assert (at[10.0] - at[1.0]) / at[0.01] == pytest.approx(per_decade, rel=0.03)
    assert creep.step_response([10.0])[0] == pytest.approx(at[10.0], rel=1e-3)


def test_creep_settles_at_its_static_gain_and_zero_creep_is_a_wire():
    creep = Creep(per_decade=0.02, first_time_constant_s=0.01, decades=2)
    out = run_creep(creep, np.ones(20000), 1e-3)
    assert out[-1] == pytest.approx(creep.static_gain, rel=1e-6)
    drive = np.sin(np.arange(1000) * 0.01)
    assert np.array_equal(run_creep(Creep(per_decade=0.0), drive, 1e-3), drive)


@pytest.mark.parametrize("field, value", [("per_decade", -0.01), ("per_decade", 0.5),
                                          ("first_time_constant_s", 0.0), ("decades", 0)])
def test_bad_settings_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=f"creep {field}"):
        Creep(**{field: value})
