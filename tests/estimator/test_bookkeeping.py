"""The bookkeeping both estimators share (``bookkeeping.py``): one integer state layout, one
cause table shape, restarts and samples counted the same way, the same reset tail and block
check."""
import math

import numpy as np
import pytest

from nanopos_estimator import bookkeeping as bk
from nanopos_estimator.algebraic import AlgebraicEstimator
from nanopos_estimator.methods import METHODS

T_S = 1e-4


def _every_estimator():
    return [m.build(T_S, {}) for m in METHODS.values()]


def test_the_layout_and_the_cause_table():
    assert bk.N_INT_STATE == bk.COUNTS + bk.N_CAUSES
    assert bk.OWN_SLOTS == min(bk.INVALID, bk.SAMPLE, bk.LAST_CAUSE, bk.LAST_SAMPLE, bk.COUNTS)
    table = bk.cause_table("a", "b", "c")
    assert len(table) == bk.N_CAUSES
    assert (table[bk.ACCEPTED], table[bk.NON_FINITE], table[bk.REQUESTED]) == (
        "accepted", "non_finite", "requested")
    assert [table[i] for i in bk.OWN_CAUSES] == ["a", "b", "c"]


@pytest.mark.parametrize("estimator", _every_estimator(), ids=list(METHODS))
def test_every_estimator_keeps_the_shared_state(estimator):
    assert isinstance(estimator, bk.RestartBookkeeping)
    assert estimator._istate.shape == (bk.N_INT_STATE,) and estimator._istate.dtype == np.int64
    counts = estimator.restart_counts
    assert list(counts) == list(estimator.CAUSES) and len(counts) == bk.N_CAUSES
    assert estimator.restarts == 0 and estimator.samples_seen == 0
    assert estimator.last_reset_reason == ""


@pytest.mark.parametrize("name", list(METHODS))
def test_samples_restarts_and_reset_are_counted_alike(name):
    estimator = METHODS[name].build(T_S, {})
    rng = np.random.default_rng(1)
    u, y = rng.standard_normal(700), rng.standard_normal(700)
    y[100:110] = np.nan          # one run of bad samples
    y[300] = np.inf              # another
    for k in range(0, 700, 70):
        estimator.update(u[k:k + 70], y[k:k + 70])
    assert estimator.samples_seen == 700
    counts = estimator.restart_counts
    assert counts["non_finite"] == 2 and counts["requested"] == 0
    assert estimator.restarts == sum(counts.values())
    before = estimator.restarts
    estimator.reset()
    assert estimator.last_reset_reason == "reset requested"
    estimator.reset("mode changed")
    assert estimator.last_reset_reason == "mode changed"
    assert estimator.restart_counts["requested"] == 2 and estimator.restarts == before + 2
    assert estimator.samples_seen == 700            # reset does not restart the sample count
    assert estimator._istate[bk.LAST_SAMPLE] == 700


@pytest.mark.parametrize("name", list(METHODS))
def test_a_reset_inside_a_bad_run_counts_the_next_bad_sample_again(name):
    """The reset tail takes the input as finite: the next non-finite sample starts a new run."""
    estimator = METHODS[name].build(T_S, {})
    estimator.update(np.zeros(5), np.full(5, np.nan))
    estimator.reset("requested inside a bad run")
    estimator.update(np.zeros(5), np.full(5, np.nan))
    assert estimator.restart_counts["non_finite"] == 2
    assert "non-finite input" in estimator.last_reset_reason
    assert "sample 5 " in estimator.last_reset_reason


@pytest.mark.parametrize("u, y", [(np.zeros(3), np.zeros(4)), (np.zeros((2, 2)), np.zeros(4)),
                                  (np.zeros(4), np.zeros((4, 1)))])
def test_block_arrays_refuse_other_shapes_with_one_line(u, y):
    with pytest.raises(ValueError) as err:
        bk.block_arrays(u, y)
    assert "1-D arrays of equal length" in str(err.value) and "\n" not in str(err.value)
    for estimator in _every_estimator():
        with pytest.raises(ValueError, match="equal length"):
            estimator.update(u, y)


def test_block_arrays_give_contiguous_floats():
    u, y = bk.block_arrays([1, 2, 3], np.arange(6)[::2])
    assert u.dtype == y.dtype == np.float64 and u.flags.c_contiguous and y.flags.c_contiguous


def test_the_kernel_helpers():
    istate = np.zeros(bk.N_INT_STATE, dtype=np.int64)
    istate[bk.LAST_CAUSE] = -1
    assert bk.next_sample(istate) == 0 and bk.next_sample(istate) == 1
    assert istate[bk.SAMPLE] == 2
    bk.count_restart(istate, bk.ACCEPTED, 7)       # an accepted estimate is not remembered
    assert istate[bk.LAST_CAUSE] == -1 and istate[bk.COUNTS + bk.ACCEPTED] == 1
    bk.count_restart(istate, bk.OWN_CAUSES[0], 9)
    assert (istate[bk.LAST_CAUSE], istate[bk.LAST_SAMPLE]) == (bk.OWN_CAUSES[0], 9)
    assert bk.starts_invalid_run(istate) and not bk.starts_invalid_run(istate)
    assert istate[bk.INVALID] == 1


def test_the_kernel_divides_as_numpy_does():
    """``kernel`` is numba with ``error_model="numpy"``: 1/0 is inf, 0/0 NaN, no exception."""
    @bk.kernel
    def divide(a, b):
        return a / b

    assert divide(1.0, 0.0) == math.inf and math.isnan(divide(0.0, 0.0))


def test_a_subclass_says_what_its_own_causes_mean():
    class Counting(bk.RestartBookkeeping):
        CAUSES = bk.cause_table("x", "y", "z")
        sample_time_s = 0.5

        def __init__(self):
            self._start_bookkeeping()

        def _describe_restart(self, cause, sample, t_s):
            return f"{self.CAUSES[cause]} at {sample} ({t_s} s)"

    counting = Counting()
    bk.count_restart(counting._istate, bk.OWN_CAUSES[1], 4)
    assert counting.last_reset_reason == "y at 4 (2.0 s)"
    assert counting.restart_counts == {"accepted": 0, "x": 0, "y": 1, "z": 0, "non_finite": 0,
                                       "requested": 0}
    counting._count_reset("")
    assert counting.last_reset_reason == "reset requested" and counting.restarts == 2
    assert AlgebraicEstimator.CAUSES[bk.OWN_CAUSES[0]] == "timeout"
