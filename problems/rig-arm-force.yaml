# The seed's 2-DOF rig (§4.1, Table 4.1) force-based as in §4.2.1:
# desired impedance m_d = 50, b_d = 439.8, k_d = 1974 (Figures 4.5-4.7).
# The Table 4.1 arm itself instead of its mass, at the contact pose q = (-1.2042, 1.2) rad of
# problems/rigs/table-4.1.yaml (tip 0.235 m in front of the base, elbow bent 1.2 rad): its mass
# along the normal there is 9.7556 kg, free or held tangent alike (the normal is a principal
# direction of the arm's mobility at that pose), the mass of problems/rig-force.yaml.
# Base: 11.97 kg (Table 4.1) with its first mode at 7 Hz and damping ratio 0.05 (as
# problems/lab-rig.yaml). (3.55) rules out every Q on this rig, so phase: known.
name: rig-arm-force
scheme: force
manipulator:
  arm:
    links:                     # Table 4.1, from the base outward
      - {mass: 6.97, inertia: 0.2262, length: 0.202, com: 0.0524}
      - {mass: 2.76, inertia: 0.0098, length: 0.1625, com: 0.1288}
    joints: [-1.2042, 1.2]
  normal: [1.0, 0.0]           # the wall's normal: the base's X axis
  law_mass: pose               # the law uses m_n of the current pose
  tangential: held             # the rig holds the tangent (base Y) with a stiff PD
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
