# The seed's example (problems/seed-fig3-13.yaml) run by the stock ros2_control
# admittance_controller: a 10 kg manipulator on a 15 kg base with its mode near 50 rad/s,
# desired impedance 1 kg / 1.4 N s/m / 1 N/m, and the robot's own position loop fixed at
# the seed's servo for alpha = 20 (kp = alpha (m/m_d) k_d = 200 N/m, kd = 280 N s/m).
# synth designs the four stock parameters for (3.55) with the base's phase unknown,
# the sampled loop at 1 kHz with one sample of delay checked against walls of 1e2 to 1e7 N/m.
name: stock-seed-fig3-13
scheme: position
law: admittance_controller
manipulator: {mass: 10.0}
desired: {mass: 1.0, damping: 1.4, stiffness: 1.0}
base:
  scenarios:
    - modes:
        - {mass: 15.0, damping: 300.0, stiffness: 37500.0}
servo: {kp: 200.0, kd: 280.0}
admittance:
  mass: {min: 0.01, max: 100.0}
  damping_ratio: {min: 0.05, max: 10.0}
  stiffness: {min: 0.1, max: 1.0e4}
  filter_coefficient: {min: 0.001, max: 1.0}
grid: {w_min: 0.1, w_max: 1000.0, points: 2000}
objective:
  band: [0.1, 10.0]
runtime: {sample_time: 0.001, delay_samples: 1}
