# ros2_control parameter file for ros2_controllers' admittance_controller on a six-joint arm with a
# wrist force/torque sensor (a UR-type arm is shown). Values marked PLACEHOLDER are your robot's: the
# joint, link and sensor names of your robot description. The keys under admittance_controller are
# those of admittance_controller_parameters.yaml beside this file (ros2_controllers' definition); every
# parameter without a default there is given here.
#
# The synth part: `synth run` (or `synth export --format ros2`) writes <name>_ros2.yaml, a fragment
# with the design's admittance.{selected_axes, mass, damping_ratio, stiffness, joint_damping},
# ft_sensor.filter_coefficient and update_rate. Merge it into this file with
#
#   python -c "import sys, yaml; from synth.export.ros2 import merge_into; yaml.safe_dump(merge_into(yaml.safe_load(open(sys.argv[1])), yaml.safe_load(open(sys.argv[2]))), sys.stdout, sort_keys=False)" \
#       examples/ros2/admittance_controller.yaml results/seed-fig3-13/seed_fig3_13_ros2.yaml > controllers.yaml
#
# merge_into replaces the keys the fragment gives (lists whole), keeps every other key of this file,
# sets controller_manager.update_rate to the fragment's update_rate (1/Ts: the design's filters assume
# that period), and adds the fragment's synth_controller block (status, expressible_as_admittance, the
# filter chains). The merged file has no comments: read the fragment's before using it. If the
# fragment says expressible_as_admittance: false (the design has Q != 1), admittance_controller renders
# only the desired impedance, not the verified design: run the exported C/C++ controller in a
# controller plugin instead (README, "Exported controllers").

controller_manager:
  ros__parameters:
    update_rate: 1000  # [Hz]; the merge sets it to the fragment's update_rate (1/Ts)

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    admittance_controller:
      type: admittance_controller/AdmittanceController

admittance_controller:
  ros__parameters:
    update_rate: 1000  # [Hz] this controller's rate; the merge sets the fragment's

    joints:  # PLACEHOLDER: the arm's joints, base to tip
      - shoulder_pan_joint
      - shoulder_lift_joint
      - elbow_joint
      - wrist_1_joint
      - wrist_2_joint
      - wrist_3_joint

    # What the controller writes to the hardware; position for a position-controlled arm.
    command_interfaces:
      - position

    # What it reads from each joint.
    state_interfaces:
      - position
      - velocity

    # The references it exports for a controller chained in front (e.g. joint_trajectory_controller).
    chainable_command_interfaces:
      - position
      - velocity

    kinematics:
      plugin_name: kinematics_interface_kdl/KinematicsInterfaceKDL
      plugin_package: kinematics_interface
      base: base_link  # PLACEHOLDER: the arm's base link; the arm's own base, the flexible base is below it
      tip: tool0  # PLACEHOLDER: the end-effector link
      alpha: 0.0005  # damping of the Jacobian pseudo-inverse

    ft_sensor:
      name: tcp_fts_sensor  # PLACEHOLDER: the sensor's name in the robot description (<name>/force.x, ...)
      frame:
        id: tool0  # PLACEHOLDER: the link the wrench is measured in
      filter_coefficient: 0.05  # replaced by the merge: the design's runtime.force_filter (1.0: none)

    control:
      frame:
        id: tool0  # PLACEHOLDER: the frame the admittance is computed in; its axis along the contact normal is the one the fragment selects

    fixed_world_frame:
      frame:
        id: base_link  # PLACEHOLDER: a frame in which gravity points down (negative z)

    gravity_compensation:
      frame:
        id: tool0  # PLACEHOLDER: the frame CoG.pos is given in (usually the sensor's)
      CoG:
        pos: [0.0, 0.0, 0.05]  # PLACEHOLDER [m]: the tool's centre of gravity in that frame
        force: 9.81  # PLACEHOLDER [N]: the tool's weight, mass * 9.81

    admittance:
      # All five replaced by the merge: the design's contact axis alone selected, the desired
      # impedance m_d, zeta = b_d / (2 sqrt(m_d k_d)), k_d on every axis, no joint damping.
      selected_axes: [false, false, true, false, false, false]
      mass: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # [kg] (rotational axes [kg m^2])
      damping_ratio: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      stiffness: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]  # [N/m] (rotational axes [N m/rad])
      joint_damping: 0.0
