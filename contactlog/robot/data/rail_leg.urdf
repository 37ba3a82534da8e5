<?xml version="1.0"?>
<!--
  The single leg on a vertical rail of Hwangbo et al. (IROS 2016), section III, Table I.
  Masses and inertias are Table I's. The paper gives no link lengths; we assume 0.25 m
  for thigh and shank, with the centres of mass r2 = 0.043 m and r3 = 0.039 m below the
  hip and knee joints (Table I's r read as joint-to-CoM distance). Joints rotate about y,
  the leg moves in the x-z plane. Torque limit 30 Nm, speed limit 25 rad/s (Table I).
  The foot is a 2 cm sphere at the shank's end; frame `foot` is its centre.
-->
<robot name="rail_leg">
  <link name="world"/>
  <link name="base">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5.449"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.05"/>
    </inertial>
    <visual><geometry><box size="0.2 0.2 0.1"/></geometry></visual>
  </link>
  <joint name="rail" type="prismatic">
    <parent link="world"/>
    <child link="base"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0" upper="1.5" effort="0" velocity="10"/>
  </joint>
  <link name="thigh">
    <inertial>
      <origin xyz="0 0 -0.043"/>
      <mass value="2.48"/>
      <inertia ixx="0.0318" ixy="0" ixz="0" iyy="0.0318" iyz="0" izz="0.001"/>
    </inertial>
    <visual><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.03" length="0.25"/></geometry></visual>
  </link>
  <joint name="hip" type="revolute">
    <parent link="base"/>
    <child link="thigh"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="30" velocity="25"/>
  </joint>
  <link name="shank">
    <inertial>
      <origin xyz="0 0 -0.039"/>
      <mass value="0.31"/>
      <inertia ixx="0.01383" ixy="0" ixz="0" iyy="0.01383" iyz="0" izz="0.0005"/>
    </inertial>
    <visual><origin xyz="0 0 -0.125"/><geometry><cylinder radius="0.02" length="0.25"/></geometry></visual>
  </link>
  <joint name="knee" type="revolute">
    <parent link="thigh"/>
    <child link="shank"/>
    <origin xyz="0 0 -0.25"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="30" velocity="25"/>
  </joint>
  <link name="foot">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
    <collision><geometry><sphere radius="0.02"/></geometry></collision>
    <visual><geometry><sphere radius="0.02"/></geometry></visual>
  </link>
  <joint name="foot_fixed" type="fixed">
    <parent link="shank"/>
    <child link="foot"/>
    <origin xyz="0 0 -0.25"/>
  </joint>
</robot>
