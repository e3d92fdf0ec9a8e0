"""Simulation-time stamps: a stamp written in place is the stamp built anew."""
import pytest
from builtin_interfaces.msg import Time

from nanopos_common.stamps import seconds, set_stamp, stamp


@pytest.mark.parametrize("time_s", [0.0, 1e-9, 0.001, 0.9999999996, 1.0, 3.3, 257.0000000004])
def test_set_stamp_writes_the_stamp_that_stamp_builds(time_s):
    kept = Time(sec=99, nanosec=5)
    set_stamp(kept, time_s)
    built = stamp(time_s)
    assert (kept.sec, kept.nanosec) == (built.sec, built.nanosec)
    assert 0 <= kept.nanosec < 1_000_000_000
    assert seconds(kept) == pytest.approx(time_s, abs=1e-9)
