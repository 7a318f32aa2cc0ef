# The seed's example (problems/seed-fig3-13.yaml) as it runs: sampled at 1 ms with
# one sample of computation delay. Every design that meets (3.55) in continuous
# time only (the seed's lag, the continuous optimum) goes unstable against a
# 1e5 N/m wall; runtime.wall_stiffness makes stability of the sampled loop
# against every wall from 1e2 to 1e5 N/m a constraint of the synthesis. A
# second-order rational Q meets it and (3.55).
name: seed-sampled-1e5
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
  structure: rational
  order: 2
  tau: {min: 0.001, max: 10.0}
  damping: {min: 0.01, max: 50.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
runtime:
  sample_time: 0.001
  delay_samples: 1
  wall_range: [1.0e2, 1.0e7]
  wall_stiffness: [1.0e2, 1.0e5]
