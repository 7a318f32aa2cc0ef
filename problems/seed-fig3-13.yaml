# The seed's example (Figures 3.11-3.16): a 10 kg arm on a 15 kg base mode at
# 50 rad/s with damping ratio 0.2, desired impedance 1 s^2 + 1.4 s + 1.
name: seed-fig3-13
scheme: position
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  scenarios:
    - modes:
        - {mass: 15.0, damping: 300.0, stiffness: 37500.0}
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
