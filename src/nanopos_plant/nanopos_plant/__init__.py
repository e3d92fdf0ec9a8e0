"""nanopos_plant: the stage models (modal stage, DAQ chain and its discretisation, piezo
hysteresis and creep, payload events, references, the scanned sample), stage identification."""
