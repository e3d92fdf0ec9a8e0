"""nanopos_controller: control-law kernels, tuning rules, stability checks and their nodes."""
