# ROS 2 parameters exported by synth for problem: rig-arm-force (status verified)
#
# NOT FOR ros2_control's stock admittance_controller: this file has no admittance_controller
# parameters, so that controller refuses to load it. The stock controller does not run this design:
#   the design is of the seed's law, not law: admittance_controller: the stock controller's update (spring on the measured displacement, its own wrench smoothing and the robot's position loop) is not the loop controller.json certifies.
#   the filter Q(s) is not 1 (numerator degree 1, denominator degree 1), so the force feed-forward (m/m_d)/Q - 1 is of higher order than the admittance M s^2 + D s + K that admittance_controller renders.
# Run the design with the exported C/C++ controller (synth export --format c or cpp) in a controller
# plugin; synth_controller below gives its settings and the sampled blocks as filter chains. To use
# the stock controller instead, design for it: law: admittance_controller in the problem.
#
# Sign of the measured force: f_e is the force the environment exerts on the arm along the contact normal X, X pointing from the robot into the environment (m s^2 X = F + f_e): a wall the tool presses into pushes back, so f_e is negative.
# Check on the robot: push the tool back toward the robot by hand; f_e on the contact axis must read negative (if positive, negate it).

# The exported sampled law, for a custom controller (SI units):
#   F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k], f[k] = f[k-1] + c (F_e[k] - f[k-1]) (f = F_e without force_filter), then |F[k]| <= output_limit and |F[k] - F[k-1]| <= rate_limit sample_time
# with each chain a cascade of filters/TransferFunctionFilterDouble sections:
#   force_path: H(z), the block that runs; filter: Q(z); prefilter: the force feed-forward (m/m_d)/Q(z) - 1.
synth_controller:
  ros__parameters:
    expressible_as_admittance: false
    not_expressible_because: "the design is of the seed's law, not law: admittance_controller: the stock controller's update (spring on the measured displacement, its own wrench smoothing and the robot's position loop) is not the loop controller.json certifies; the filter Q(s) is not 1 (numerator degree 1, denominator degree 1), so the force feed-forward (m/m_d)/Q - 1 is of higher order than the admittance M s^2 + D s + K that admittance_controller renders"
    problem: "rig-arm-force"
    status: "verified"
    verified: true
    force_filter_coefficient: 1.0
    sample_time: 0.001
    method: "tustin"
    prewarp: 43.98203476179567
    delay_samples: 1
    contact_axis: "z"
    kp: 385.14984336091715
    kd: 85.80998029895207
    velocity: "measured"
    force_path:
      filter1:
        name: force_path_section_1
        type: filters/TransferFunctionFilterDouble
        params:
          a: [1.0, -0.8521447770675401, 0.0]
          b: [0.22292113882713824, -0.34192812672792106, 0.0]
    filter:
      filter1:
        name: filter_section_1
        type: filters/TransferFunctionFilterDouble
        params:
          a: [1.0, -0.9764103881143601, 0.0]
          b: [0.15954534048767194, -0.13595572860203198, 0.0]
    prefilter:
      filter1:
        name: prefilter_section_1
        type: filters/TransferFunctionFilterDouble
        params:
          a: [1.0, -0.8521447770675401, 0.0]
          b: [0.22292113882713824, -0.34192812672792106, 0.0]
    # The law takes the arm's mass along the contact normal as a runtime input (manipulator.law_mass: pose):
    # the mass must be updated every sample from the current pose q, m = 1/(n^T J(q) M(q)^-1 J(q)^T n)
    # (tangential directions free; n^T (J(q) M(q)^-1 J(q)^T)^-1 n when held), M the joint-space inertia,
    # J the translational tip Jacobian, n the contact normal, within [9.755568474187365, 9.755568474187365] kg.
    # the law per unit mass, scaled by the mass m [kg] of the current pose every sample:
    #   F[k] = m[k] (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k]) - kd_a v_rel[k]) - f[k]
    #   m[k] [kg]: the arm's mass along the contact normal n at the current pose q, m_n = 1/(n^T J(q) M(q)^-1 J(q)^T n) with the tangential directions free, n^T (J(q) M(q)^-1 J(q)^T)^-1 n when a stiff tangential impedance holds them
    #   a non-finite or non-positive mass, or one outside mass_range, is not used: the runtime keeps the last good mass (nominal_mass after a reset) and sets the mass flag until reset
    mass_input:
      enabled: true
      law: "F[k] = m[k] (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k]) - kd_a v_rel[k]) - f[k]"
      nominal_mass: 9.755568474187365
      mass_min: 9.755568474187365
      mass_max: 9.755568474187365
      kp_per_kg: 39.480000000000004
      kd_per_kg: 8.796000000000001
      force_path_per_kg:
        filter1:
          name: force_path_per_kg_section_1
          type: filters/TransferFunctionFilterDouble
          params:
            a: [1.0, -0.8521447770675401, 0.0]
            b: [0.1253562149722912, -0.12239911051364202, 0.0]
