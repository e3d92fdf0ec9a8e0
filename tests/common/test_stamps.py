"""Simulation-time stamps: the parts written into CDR bytes are the stamp built as a message."""
import pytest

from nanopos_common.stamps import seconds, stamp, stamp_parts


@pytest.mark.parametrize("time_s", [0.0, 1e-9, 0.001, 0.9999999996, 1.0, 3.3, 257.0000000004])
def test_stamp_parts_are_the_stamp_that_stamp_builds(time_s):
    sec, nanosec = stamp_parts(time_s)
    built = stamp(time_s)
    assert (sec, nanosec) == (built.sec, built.nanosec)
    assert 0 <= nanosec < 1_000_000_000
    assert seconds(built) == pytest.approx(time_s, abs=1e-9)
