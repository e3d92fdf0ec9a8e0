"""The lockstep barrier and the real-time pacer, without ROS."""
import pytest

from nanopos_rig.lockstep import LockstepBarrier, Pacer


def _names(peers):
    return [p.name for p in peers]


def test_a_block_waits_for_every_named_peer_and_the_controller_only_on_convergence():
    barrier = LockstepBarrier()
    barrier.wait_for(["estimator", "supervisor", "controller"])
    assert _names(barrier.pending(0)) == ["estimator", "supervisor"]
    barrier.estimate(0, converged=True)
    assert _names(barrier.pending(0)) == ["supervisor", "controller"]
    barrier.answered("supervisor", 0)
    barrier.answered("controller", 0)
    assert barrier.pending(0) == []
    barrier.estimate(1, converged=False)
    barrier.answered("supervisor", 1)
    assert barrier.pending(1) == []       # no converged estimate: no tuning to wait for


def test_an_answer_for_a_later_block_answers_the_earlier_ones():
    barrier = LockstepBarrier()
    barrier.wait_for(["estimator"])
    barrier.estimate(5, converged=False)
    assert barrier.pending(3) == [] and _names(barrier.pending(6)) == ["estimator"]


def test_a_timed_out_peer_is_not_waited_for_until_it_answers_again():
    barrier = LockstepBarrier()
    barrier.wait_for(["estimator", ""])
    barrier.time_out(barrier.pending(0))
    assert barrier.pending(1) == [] and barrier.absent() == ["estimator"]
    assert barrier.peers["estimator"].timeouts == 1
    assert barrier.estimate(1, converged=False) is True        # it came back
    assert barrier.absent() == [] and _names(barrier.pending(2)) == ["estimator"]
    assert barrier.estimate(2, converged=False) is False


def test_block_done_forgets_the_previous_convergence_only():
    barrier = LockstepBarrier()
    barrier.wait_for(["controller"])
    barrier.estimate(0, converged=True)
    barrier.estimate(1, converged=True)
    barrier.block_done(1)
    assert barrier.pending(0) == []                      # block 0's need is gone
    assert _names(barrier.pending(1)) == ["controller"]  # block 1's is kept


def test_unknown_peer_names_are_refused():
    with pytest.raises(ValueError, match="lockstep_peers: unknown peers \\['planner'\\]"):
        LockstepBarrier().wait_for(["estimator", "planner"])


def test_the_pacer_gives_each_block_its_due_time():
    pacer = Pacer(0.001)
    pacer.start(10.0)
    assert pacer.due_s(0) == pytest.approx(10.001) and pacer.due_s(9) == pytest.approx(10.01)
    assert not pacer.late(0, 10.0005) and pacer.late(0, 10.0011)
    with pytest.raises(ValueError, match="block_s"):
        Pacer(0.0)
