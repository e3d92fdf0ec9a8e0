"""nanopos_bringup: scenarios, launch, recording, replay, inspection and reports."""
