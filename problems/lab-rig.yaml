# The seed's 2-DOF lab rig (Table 4.1, section 4.2.2): base mass 11.97 kg with its
# first mode near 7 Hz (44 rad/s), position-based control with the experiment's
# servo 560.3 s + 25148 and desired impedance m_d = 25, b_d = 439.82, k_d = 3947.8
# (2 Hz, damping ratio 0.7). Chosen, not given by the seed: an effective arm mass of
# 6 kg along the contact normal and a base damping ratio of 0.05.
# The (3.55) bound |B G_b| reaches about 6 at the base mode, so no Q can meet (3.55):
# with the base phase trusted (robustness.phase: known) the exact no-crossing and
# stability conditions are required instead.
name: lab-rig
scheme: position
manipulator: {mass: 6.0}
desired: {mass: 25.0, damping: 439.82, stiffness: 3947.8}
base:
  scenarios:
    - modes:
        - {mass: 11.97, damping: 52.65, stiffness: 23155.0}
servo: {kp: 25148.0, kd: 560.3}
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 12.0]
robustness: {phase: known}
