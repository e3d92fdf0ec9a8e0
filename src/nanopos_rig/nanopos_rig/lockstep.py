"""The rig's pacing, without ROS: the lockstep barrier and the real-time pacer (DESIGN.md,
Pacing).

``LockstepBarrier`` answers "which peers does block k still wait for": each peer named in the
rig's ``lockstep_peers`` must answer block k (its last answered block >= k), the controller only
when estimate k converged, since it answers converged estimates only. A peer silent for the
rig's time-out is set absent and not waited for until it answers again. ``Pacer`` gives the wall
time each block is due at in ``realtime`` pacing: block k at ``t0 + (k + 1) * block length``.
"""
from __future__ import annotations

import dataclasses

__all__ = ["PEERS", "Peer", "LockstepBarrier", "Pacer"]

PEERS = ("estimator", "supervisor", "controller")


@dataclasses.dataclass
class Peer:
    """What the rig knows of one lockstep peer."""

    name: str
    last_block: int = -1
    present: bool = True
    timeouts: int = 0


class LockstepBarrier:
    """The answers the rig has of its lockstep peers, block by block."""

    def __init__(self):
        self.peers = {name: Peer(name) for name in PEERS}
        self.waited_for: tuple[str, ...] = ()
        self._converged_blocks: set[int] = set()

    def wait_for(self, names) -> None:
        """Wait for the peers ``names`` from the next block on (empty names are skipped)."""
        unknown = [n for n in names if n and n not in self.peers]
        if unknown:
            raise ValueError(f"lockstep_peers: unknown peers {unknown}; known: {list(PEERS)}")
        self.waited_for = tuple(n for n in names if n)

    def estimate(self, block: int, converged: bool) -> bool:
        """The estimator answered ``block``; True when it came back from absence."""
        if converged:
            self._converged_blocks.add(block)
        return self.answered("estimator", block)

    def answered(self, name: str, block: int) -> bool:
        """Peer ``name`` answered ``block``; True when it came back from absence."""
        peer = self.peers[name]
        peer.last_block = max(peer.last_block, block)
        came_back = not peer.present
        peer.present = True
        return came_back

    def pending(self, block: int) -> list[Peer]:
        """The present peers that have not answered ``block`` yet."""
        waiting = []
        for name in self.waited_for:
            peer = self.peers[name]
            if not peer.present or peer.last_block >= block:
                continue
            if name == "controller" and block not in self._converged_blocks:
                continue
            waiting.append(peer)
        return waiting

    def time_out(self, peers) -> None:
        """``peers`` stayed silent past the time-out: run on without them."""
        for peer in peers:
            peer.present = False
            peer.timeouts += 1

    def block_done(self, block: int) -> None:
        """Forget what only block ``block - 1`` needed (answers may still come for ``block``)."""
        self._converged_blocks.discard(block - 1)

    def absent(self) -> list[str]:
        return [name for name in self.waited_for if not self.peers[name].present]


class Pacer:
    """Due times of blocks in ``realtime`` pacing, from the wall time of the start."""

    def __init__(self, block_s: float):
        if not block_s > 0:
            raise ValueError(f"block_s must be > 0, got {block_s!r}")
        self.block_s = block_s
        self.start_s = 0.0

    def start(self, now_s: float) -> None:
        self.start_s = now_s

    def due_s(self, block_number: int) -> float:
        """When the ``block_number``-th block (from 0) of the run is due."""
        return self.start_s + (block_number + 1) * self.block_s

    def late(self, block_number: int, now_s: float) -> bool:
        """True when a block finished at ``now_s`` missed its due time."""
        return now_s > self.due_s(block_number)
