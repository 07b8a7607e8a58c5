<?xml version="1.0"?>
<!--
  CICESE two-link direct-drive vertical arm (Reyes & Kelly, Robotica 15, 1997), as used in
  Santibanez, Kelly & Llama, "Asymptotic stable tracking for robot manipulators via sectorial
  fuzzy control". Both joints rotate about the world y axis (horizontal); gravity acts in the
  x-z plane. q = (0, 0) is the arm hanging straight down.
  Units: m, kg, kg m^2, N m, rad, rad/s; damping = viscous friction [N m s/rad],
  friction = Coulomb friction [N m].
-->
<robot name="cicese_arm2">
  <material name="pedestal_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="link1_blue"><color rgba="0.15 0.40 0.80 1"/></material>
  <material name="link2_orange"><color rgba="0.95 0.55 0.10 1"/></material>
  <material name="hub_black"><color rgba="0.10 0.10 0.10 1"/></material>

  <link name="base">
    <visual>
      <origin xyz="0 -0.08 -0.30" rpy="0 0 0"/>
      <geometry><box size="0.16 0.06 0.80"/></geometry>
      <material name="pedestal_grey"/>
    </visual>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1416" upper="3.1416" effort="150" velocity="6.2832"/>
    <dynamics damping="2.288" friction="7.17"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0 0 -0.091" rpy="0 0 0"/>
      <mass value="23.902"/>
      <inertia ixx="1.266" ixy="0" ixz="0" iyy="1.266" iyz="0" izz="0.1266"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.225" rpy="0 0 0"/>
      <geometry><box size="0.06 0.05 0.45"/></geometry>
      <material name="link1_blue"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.06" length="0.07"/></geometry>
      <material name="hub_black"/>
    </visual>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 -0.45" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2832" upper="6.2832" effort="15" velocity="12.5664"/>
    <dynamics damping="0.175" friction="1.734"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0 0 -0.048" rpy="0 0 0"/>
      <mass value="3.880"/>
      <inertia ixx="0.093" ixy="0" ixz="0" iyy="0.093" iyz="0" izz="0.0093"/>
    </inertial>
    <visual>
      <origin xyz="0 0.06 -0.225" rpy="0 0 0"/>
      <geometry><box size="0.04 0.04 0.45"/></geometry>
      <material name="link2_orange"/>
    </visual>
    <visual>
      <origin xyz="0 0.06 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.04" length="0.05"/></geometry>
      <material name="hub_black"/>
    </visual>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0 0.06 -0.45" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <visual>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="hub_black"/>
    </visual>
  </link>
</robot>
