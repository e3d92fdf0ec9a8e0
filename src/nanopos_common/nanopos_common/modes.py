"""The rig's operating modes: the values of ``nanopos_interfaces/SupervisorMode``."""

__all__ = ["CLOSED_LOOP", "OPEN_LOOP_IDENTIFICATION"]

CLOSED_LOOP = 0
OPEN_LOOP_IDENTIFICATION = 1   # seed 001, POEDM: u = r + r2, the closed-loop law set aside
