# The seed's lab rig (§4.1, Table 4.1) for synth simulate --engine mujoco --rig:
# the two-link arm in the horizontal plane, at the contact pose with the wall normal
# along the base's X axis (the wall faces -X, §4.1.2). At this pose the arm's mass along
# the normal is 9.7556 kg (problems/rig-*.yaml); the tangent (base Y) is held by a PD
# at 100 rad/s with damping ratio 0.7.
rig:
  arm:
    links:
      - {mass: 6.97, inertia: 0.2262, length: 0.202, com: 0.0524}
      - {mass: 2.76, inertia: 0.0098, length: 0.1625, com: 0.1288}
  pose: [-1.2042, 1.2]
  normal: [1.0, 0.0]
  tangential_frequency: 100.0
  tangential_damping_ratio: 0.7
