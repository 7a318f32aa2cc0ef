# The lab rig's two-link arm (problems/rig-arm-position.yaml, Table 4.1) run by the stock
# ros2_control admittance_controller: the mass along the wall normal at the pose, the
# tangent held; the robot's own position loop 560.3 s + 25148; desired impedance
# 25 kg / 439.82 N s/m / 3947.8 N/m (2 Hz, damping ratio 0.7); 1 kHz with one sample of
# delay, required to hold walls from 100 N/m to 1e5 N/m.
name: stock-rig-arm
scheme: position
law: admittance_controller
manipulator:
  arm:
    links:
      - {mass: 6.97, inertia: 0.2262, length: 0.202, com: 0.0524}
      - {mass: 2.76, inertia: 0.0098, length: 0.1625, com: 0.1288}
    joints: [-1.2042, 1.2]
  normal: [1.0, 0.0]
  tangential: held
desired: {mass: 25.0, damping: 439.82, stiffness: 3947.8}
base:
  scenarios:
    - modes:
        - {mass: 11.97, damping: 52.65, stiffness: 23155.0}
servo: {kp: 25148.0, kd: 560.3}
admittance:
  mass: {min: 0.1, max: 200.0}
  damping_ratio: {min: 0.05, max: 10.0}
  stiffness: {min: 100.0, max: 1.0e5}
  filter_coefficient: {min: 0.001, max: 1.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 12.0]
robustness: {phase: known}
runtime: {sample_time: 0.001, delay_samples: 1, wall_stiffness: [100.0, 1.0e5]}
experiment: {wall_stiffness: 4.0e4, initial_penetration: 0.0054, step: 0.004, step_time: 1.0, duration: 10.0}
