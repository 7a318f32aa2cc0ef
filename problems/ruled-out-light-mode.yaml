# A lightly damped base mode (damping ratio 0.02 at 50 rad/s) under a stiff servo:
# the bound gamma|B G_b| that no filter changes exceeds 1 near the mode, so no Q
# can meet (3.55) for any alpha in the allowed range. synth says so before optimising.
name: ruled-out-light-mode
scheme: position
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  scenarios:
    - modes:
        - {mass: 15.0, damping: 30.0, stiffness: 37500.0}
  uncertainty_factor: 1.0
servo:
  alpha: {min: 20.0, max: 100.0}
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
