# The seed example with an uncertain base: modal mass, damping and stiffness each
# known only within an interval. The design must hold for every base in the box.
name: seed-uncertain-base
scheme: position
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  ranges:
    - mass: {min: 13.5, max: 16.5}
      damping: {min: 280.0, max: 320.0}
      stiffness: {min: 34000.0, max: 41000.0}
servo:
  alpha: {min: 20.0, max: 100.0}
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
