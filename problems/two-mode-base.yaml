# The seed's arm on a base with two lightly damped modes: 50 rad/s (damping
# ratio 0.06) and 150 rad/s (damping ratio 0.05). A single lag must flatten
# both; a second-order rational Q can shape them separately. Servo scales from
# alpha = 5 are allowed (at alpha = 20 the first mode's bound rules out every Q).
name: two-mode-base
scheme: position
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  scenarios:
    - modes:
        - {mass: 15.0, damping: 90.0, stiffness: 37500.0}
        - {mass: 30.0, damping: 450.0, stiffness: 675000.0}
servo:
  alpha: {min: 5.0, max: 100.0}
filter:
  structure: rational
  order: 2
  tau: {min: 0.001, max: 10.0}
  damping: {min: 0.01, max: 50.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
