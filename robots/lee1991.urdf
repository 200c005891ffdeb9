<?xml version="1.0"?>
<!--
  Lee (1991), CMU-RI-TR-91-30, section 5, eq. (46): two links in a vertical plane with
  point masses at the link ends. m1 = m2 = 0.782 kg, l1 = l2 = 0.23 m, g = 9.8 m/s^2
  (the gravity magnitude is set by smcpin.load_robot; URDF has no place for it).

  Frame convention: the arm moves in the x-z plane, gravity is along -z. The joint axes
  are -y, so q = 0 is the arm stretched horizontally along +x and positive angles lift
  it against gravity, as in the paper. Links carry no rotational inertia (point masses),
  so Pinocchio's M(q) and nonlinear effects equal eq. (46) exactly.
  Effort limits are generous (the paper's torques stay below 10 N m).
-->
<robot name="lee1991">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>

  <link name="base">
    <visual>
      <geometry><box size="0.06 0.06 0.06"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="20"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.23 0 0" rpy="0 0 0"/>
      <mass value="0.782"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.115 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.23"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0.23 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.23 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="100" velocity="20"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.23 0 0" rpy="0 0 0"/>
      <mass value="0.782"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0.115 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.012" length="0.23"/></geometry>
      <material name="blue"/>
    </visual>
    <visual>
      <origin xyz="0.23 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.025"/></geometry>
      <material name="orange"/>
    </visual>
  </link>

  <!-- the end of link 2: where the point mass m2 and the unknown payload sit -->
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="0.23 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
