# ros2_control parameter file for ros2_controllers' admittance_controller on a six-joint arm with a
# wrist force/torque sensor (a UR-type arm is shown). Values marked PLACEHOLDER are your robot's: the
# joint, link and sensor names of your robot description. The keys under admittance_controller are
# those of admittance_controller_parameters.yaml beside this file (ros2_controllers' definition); every
# parameter without a default there is given here.
#
# The synth part: for a design of law: admittance_controller,
#
#   synth export results/NAME/controller.json --format ros2 --ros2-params examples/ros2/admittance_controller.yaml
#
# writes <name>_ros2.yaml: this file, its comments kept, with the design merged in: on the contact
# axis admittance.mass, damping_ratio and stiffness as designed, selected_axes only that axis,
# joint_damping 0.0, ft_sensor.filter_coefficient the designed c, and update_rate = 1/Ts for the
# controller manager and the controller (a note says when that changes the manager's rate). Every other
# key of this file stays. A design of the seed's law (law: seed) is not run by this controller: its
# <name>_ros2.yaml has no admittance_controller parameters, and the note says to run the exported
# C/C++ controller in a controller plugin or to design with law: admittance_controller (docs/ros2.md).

controller_manager:
  ros__parameters:
    update_rate: 1000  # [Hz]; the merge sets it to 1/Ts of the design

    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster

    admittance_controller:
      type: admittance_controller/AdmittanceController

admittance_controller:
  ros__parameters:
    update_rate: 1000  # [Hz] this controller's rate; the merge sets 1/Ts of the design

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
      filter_coefficient: 0.05  # replaced by the merge: the designed c (admittance.filter_coefficient)

    control:
      frame:
        id: tool0  # PLACEHOLDER: the frame the admittance is computed in; its axis along the contact normal is the one the merge selects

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
      # Replaced by the merge on the contact axis: selected alone, the designed mass, damping ratio
      # and stiffness; the other axes keep these values. No joint damping.
      selected_axes: [false, false, true, false, false, false]
      mass: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # [kg] (rotational axes [kg m^2])
      damping_ratio: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
      stiffness: [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]  # [N/m] (rotational axes [N m/rad])
      joint_damping: 0.0
