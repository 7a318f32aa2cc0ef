# The stock ros2_control admittance_controller on the seed's lab rig (problems/lab-rig.yaml):
# base mass 11.97 kg with its first mode near 7 Hz, the robot's own position loop
# 560.3 s + 25148, an arm of 6 kg along the contact normal, a desired impedance of
# 2 kg / 177.7 N s/m / 3947.8 N/m and the controller running at 500 Hz with one sample of
# delay. Put straight into the stock controller (M = 2, damping_ratio = 1, K = 3947.8,
# filter_coefficient 0.05) that impedance crosses the negative real axis and the sampled
# loop is unstable against walls of about 2.8e3 to 7.5e3 N/m. Here synth designs the four
# stock parameters so that the loop holds every wall from 100 N/m to 1e5 N/m.
name: stock-lab-rig
scheme: position
law: admittance_controller
manipulator: {mass: 6.0}
desired: {mass: 2.0, damping: 177.7, stiffness: 3947.8}
base:
  scenarios:
    - modes:
        - {mass: 11.97, damping: 52.65, stiffness: 23155.0}
servo: {kp: 25148.0, kd: 560.3}
admittance:
  mass: {min: 0.1, max: 100.0}
  damping_ratio: {min: 0.05, max: 10.0}
  stiffness: {min: 100.0, max: 1.0e5}
  filter_coefficient: {min: 0.001, max: 1.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 12.0]
robustness: {phase: known}
runtime:
  sample_time: 0.002
  delay_samples: 1
  wall_stiffness: [100.0, 1.0e5]
