# The X/Y stage of seed 000 (Table I, both axes) with the piezo's nonlinear front end and the
# stage's cross-coupling, as a lab's open-loop stacks show them (docs/stage_nonlinear.md):
# hysteresis 12 % of the stroke, creep 2 % per decade, -30 dB from each actuator into the
# other sensor at mode 1 of the driving axis.
axes:
  x:
    plant: seed000_x
    hysteresis: {loop_width: 0.12, shape: 1.0}
    creep: {per_decade: 0.02, first_time_constant_s: 0.1, decades: 4}
  y:
    plant: seed000_y
    hysteresis: {loop_width: 0.12, shape: 1.0}
    creep: {per_decade: 0.02, first_time_constant_s: 0.1, decades: 4}
couplings:
  - {from: x, to: y, gain_db: -30, modes: [1]}
  - {from: y, to: x, gain_db: -30, modes: [1]}
