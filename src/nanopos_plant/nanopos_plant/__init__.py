"""nanopos_plant: the emulated stage and its DAQ chain (models only), references, payload events."""
