# The seed's 2-DOF rig (§4.1, Table 4.1) at the contact pose q = (-1.2042, 1.2) rad of
# problems/rigs/table-4.1.yaml, force-based as in §4.2.1:
# desired impedance m_d = 50, b_d = 439.8, k_d = 1974 (Figures 4.5-4.7).
# manipulator.mass is the Table 4.1 arm's mass along the wall normal (base X) at that pose,
# synth.model.arm.effective_mass(arm, pose, [1, 0]) = 9.7556 kg; free and held tangent agree
# there to 1e-9 (the normal is a principal direction of the arm's mobility at the pose).
# Base: 11.97 kg (Table 4.1) with its first mode at 7 Hz and damping ratio 0.05 (as
# problems/lab-rig.yaml). (3.55) rules out every Q on this rig, so phase: known.
name: rig-force
scheme: force
manipulator: {mass: 9.7556}
desired: {mass: 50.0, damping: 439.8, stiffness: 1974.0}
base:
  scenarios:
    - modes:
        - {mass: 11.97, damping: 52.65, stiffness: 23155.0}
filter:
  structure: lag
  sections: 1
  tau: {min: 0.001, max: 10.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 12.0]
robustness: {phase: known}
runtime: {sample_time: 0.001, delay_samples: 1}
# the contact test of Figures 4.5-4.6: touching the wall, a small step further in at 0.2 s
experiment: {wall_stiffness: 4.0e4, initial_penetration: 0.002, step: 0.001, step_time: 0.2, duration: 5.0}
