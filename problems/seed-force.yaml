# The seed example's plant under the force-based scheme (no servo; F = ((m/m_d)/Q - 1) F_e - (m/m_d) K (X - X_b)).
name: seed-force
scheme: force
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  scenarios:
    - modes:
        - {mass: 15.0, damping: 300.0, stiffness: 37500.0}
  uncertainty_factor: 1.0
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
