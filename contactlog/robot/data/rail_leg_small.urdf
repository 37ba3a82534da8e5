<?xml version="1.0"?>
<!--
  A small single leg on a vertical rail, about 1 kg, like the test stands of 2-3 kg
  quadrupeds (a Solo-sized leg): thigh and shank of 0.16 m rotating about y, a 1 cm foot
  sphere, actuators of 2.7 N m peak torque and 30 rad/s (brushless motors with 9:1 gears).
  Masses: base (the carriage with the hip motor) 0.60 kg, thigh 0.30 kg (with the knee
  motor, centre of mass 0.03 m below the hip), shank 0.12 kg (centre of mass 0.06 m below
  the knee), foot 0.01 kg; 1.03 kg in all. Frame `foot` is the foot sphere's centre.
-->
<robot name="rail_leg_small">
  <link name="world"/>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.60"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/>
    </inertial>
    <visual><geometry><box size="0.08 0.08 0.05"/></geometry></visual>
  </link>
  <joint name="rail" type="prismatic">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="1.0" effort="0" velocity="10"/>
  </joint>
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.03"/>
      <mass value="0.30"/>
      <inertia ixx="4e-4" ixy="0" ixz="0" iyy="4e-4" iyz="0" izz="5e-5"/>
    </inertial>
    <visual><origin xyz="0 0 -0.08"/><geometry><cylinder radius="0.015" length="0.16"/></geometry></visual>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/>
    <child link="thigh"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="2.7" velocity="30"/>
  </joint>
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.06"/>
      <mass value="0.12"/>
      <inertia ixx="2.6e-4" ixy="0" ixz="0" iyy="2.6e-4" iyz="0" izz="1e-5"/>
    </inertial>
    <visual><origin xyz="0 0 -0.08"/><geometry><cylinder radius="0.01" length="0.16"/></geometry></visual>
  </link>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.16"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="2.7" velocity="30"/>
  </joint>
  <link name="foot">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="4e-7" ixy="0" ixz="0" iyy="4e-7" iyz="0" izz="4e-7"/>
    </inertial>
    <collision><geometry><sphere radius="0.01"/></geometry></collision>
    <visual><geometry><sphere radius="0.01"/></geometry></visual>
  </link>
  <joint name="foot_fixed" type="fixed">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.16"/>
  </joint>
</robot>
