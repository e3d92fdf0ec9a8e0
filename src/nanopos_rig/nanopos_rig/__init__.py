"""nanopos_rig: the lab's real-time target, the sample loop over plant and control law, its node."""
