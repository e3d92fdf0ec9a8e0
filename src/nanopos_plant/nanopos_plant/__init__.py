"""nanopos_plant: the emulated stage, its DAQ chain, references and the rig's sample loop."""
