"""The Prandtl-Ishlinskii hysteresis: the loop a lab measures, its inverse, rate independence."""
import numpy as np
import pytest

from nanopos_plant.hysteresis import Hysteresis, run_play_operator


def _triangle(amplitude_v: float, cycles: int = 3, per_cycle: int = 4000) -> np.ndarray:
    phase = np.arange(cycles * per_cycle) / per_cycle
    return amplitude_v * (2 / np.pi) * np.arcsin(np.sin(2 * np.pi * phase))


def loop_width(u: np.ndarray, v: np.ndarray) -> float:
    """Widest vertical opening of the loop (descending minus ascending branch at one drive),
    over the output's peak-to-peak, measured on the last cycle."""
    last = slice(len(u) * 2 // 3, None)
    u, v = u[last], v[last]
    rising = np.gradient(u) > 0
    grid = np.linspace(u.min() * 0.99, u.max() * 0.99, 397)
    branch = {}
    for name, mask in (("up", rising), ("down", ~rising)):
        order = np.argsort(u[mask])
        branch[name] = np.interp(grid, u[mask][order], v[mask][order])
    return float(np.max(branch["down"] - branch["up"]) / (v.max() - v.min()))


@pytest.mark.parametrize("width", [0.0, 0.05, 0.10, 0.15])
@pytest.mark.parametrize("shape", [0.0, 1.0, 3.0])
def test_a_full_stroke_triangle_draws_the_configured_loop(width, shape):
    operator = Hysteresis(loop_width=width, stroke_v=8.0, shape=shape).operator()
    u = _triangle(8.0)
    v = run_play_operator(operator, u)
    assert loop_width(u, v) == pytest.approx(width, abs=2e-3)
    assert v.max() == pytest.approx(8.0, rel=1e-9)     # a full stroke stays a full stroke


def test_the_loop_is_narrower_at_a_smaller_stroke():
    operator = Hysteresis(loop_width=0.12, stroke_v=10.0).operator()
    u = _triangle(4.0)
    assert 0.0 < loop_width(u, run_play_operator(operator, u)) < 0.12


def test_the_inverse_undoes_the_operator():
    operator = Hysteresis(loop_width=0.14, stroke_v=10.0, shape=2.0).operator()
    rng = np.random.default_rng(4)
    u = np.cumsum(rng.normal(0.0, 0.3, 20000)).clip(-10, 10)
    v = run_play_operator(operator, u)
    assert np.max(np.abs(run_play_operator(operator.inverse(), v) - u)) < 1e-9
    assert np.max(np.abs(run_play_operator(operator, run_play_operator(operator.inverse(), u))
                         - u)) < 1e-9


def test_the_operator_is_rate_independent():
    operator = Hysteresis(loop_width=0.12, stroke_v=10.0).operator()
    slow, fast = _triangle(10.0, per_cycle=8000), _triangle(10.0, per_cycle=800)
    assert np.allclose(run_play_operator(operator, slow)[::10], run_play_operator(operator, fast))


@pytest.mark.parametrize("field, value", [("loop_width", 0.6), ("loop_width", float("nan")),
                                          ("stroke_v", 0.0), ("shape", -1.0), ("plays", 0)])
def test_bad_settings_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=f"hysteresis {field}"):
        Hysteresis(**{field: value})


def test_a_loop_wider_than_the_shape_allows_is_refused():
    with pytest.raises(ValueError, match="hysteresis loop_width must be below 0.422 with shape 1"):
        Hysteresis(loop_width=0.45, shape=1.0)
    assert Hysteresis(loop_width=0.42, shape=1.0).operator().linear_weight > 0
