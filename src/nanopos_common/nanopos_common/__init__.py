"""nanopos_common: ROS-side helpers shared by every nanopos node."""
