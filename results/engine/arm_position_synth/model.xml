<mujoco model="synth-rig">
<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
<option timestep="0.0001" integrator="Euler" gravity="0 0 0">
<flag contact="disable"/>
</option>
<visual><global offwidth="800" offheight="600"/></visual>
<worldbody>
<light pos="0 0 2" dir="0 0 -1"/>
<camera name="top" pos="0.1 0 1.0" xyaxes="1 0 0 0 1 0"/>
<geom name="wall" type="box" pos="0.24490344793051902 0.0 0.0" xyaxes="-0.0 1.0 0.0 0.0 -0.0 1.0" size="0.3 0.05 0.01" rgba="0.6 0.6 0.6 0.5"/>
<body name="base_mode1">
<joint name="base1" type="slide" axis="1.0 0.0 0.0" stiffness="23155.0" damping="52.65" armature="11.97"/>
<inertial pos="0 0 0" mass="1e-06" diaginertia="1e-09 1e-09 1e-09"/>
<body name="plate">
<inertial pos="0 0 0" mass="1e-06" diaginertia="1e-09 1e-09 1e-09"/>
<site name="plate" size="0.01"/>
<geom type="box" size="0.15 0.15 0.005" pos="0 0 -0.02" rgba="0.5 0.5 0.5 1"/>
<body name="link1" pos="0.0 0.0 0.0">
<joint name="q1" type="hinge" axis="0 0 1"/>
<inertial pos="0.0524 0.0 0.0" mass="6.97" diaginertia="0.2262 0.2262 0.2262"/>
<geom type="capsule" fromto="0.0 0.0 0.0 0.202 0.0 0.0" size="0.012" rgba="0.3 0.5 0.8 1"/>
<body name="link2" pos="0.202 0.0 0.0">
<joint name="q2" type="hinge" axis="0 0 1"/>
<inertial pos="0.1288 0.0 0.0" mass="2.76" diaginertia="0.0098 0.0098 0.0098"/>
<geom type="capsule" fromto="0.0 0.0 0.0 0.1625 0.0 0.0" size="0.012" rgba="0.3 0.5 0.8 1"/>
<body name="sensor" pos="0.1625 0.0 0.0">
<inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
<site name="tip" size="0.008" rgba="0.9 0.2 0.2 1"/>
</body>
</body>
</body>
</body>
</body>
</worldbody>
<actuator>
<motor name="tau1" joint="q1" gear="1"/>
<motor name="tau2" joint="q2" gear="1"/>
</actuator>
<sensor>
<force name="tip_force" site="tip"/>
<framepos name="tip_rel" objtype="site" objname="tip" reftype="site" refname="plate"/>
<framelinvel name="tip_vel" objtype="site" objname="tip"/>
<framelinvel name="plate_vel" objtype="site" objname="plate"/>
<framepos name="plate_pos" objtype="site" objname="plate"/>
<accelerometer name="base_acc" site="plate"/>
</sensor>
</mujoco>
