# The seed's example (Figures 3.11-3.16) on a base that is measured, not given: the plate's
# modes, their intervals and gamma come from `synth identify hammer.uff --out identified`
# (a simulated hammer test, see make_measurement.py). synth run and synth verify also check
# the design on the measured FRF itself (the data check). alpha may go below the seed's 20:
# with the identified intervals and gamma no filter meets (3.55) at alpha = 20.
name: measured-plate
scheme: position
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  measured: identified
servo:
  alpha: {min: 5.0, max: 100.0}
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
