<?xml version="1.0"?>
<!--
  A variant of Lee (1991)'s arm with each link's point mass at the middle of the link
  (0.115 m) instead of its end. Same masses, lengths, gravity (9.8) and tip frame.

  Why it exists: the torques of the paper's Table 1 are not those of eq. (46) as printed.
  With the masses at the link ends, computed torque needs 5.48 N m at joint 1 in case 1;
  the paper prints 3.6438 and 3.7569. With the masses at mid-link, joint 1 needs 3.636 N m
  and the norm of the torque vector peaks at 3.749 N m: the paper's two figures to 0.2-0.3 %.
  "smcpin reproduce lee1991" runs the experiment on this layout when given this robot.
-->
<robot name="lee1991_midmass">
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
      <origin xyz="0.115 0 0" rpy="0 0 0"/>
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
      <origin xyz="0.115 0 0" rpy="0 0 0"/>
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
