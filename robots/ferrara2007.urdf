<?xml version="1.0"?>
<!--
  Ferrara & Magnani (2007), J Intell Robot Syst 48:23-36, section 5, Table 1: the
  two-link planar arm with motors of Sciavicco & Siciliano's textbook, in a vertical plane.
    a_i  = 1 m      link lengths            l_i  = 0.5 m   centres of mass
    m_l  = 50 kg    link masses             m_m  = 5 kg    motor masses
    I_l  = 10 kg m^2 link inertias (about the centre of mass, axis of rotation)
    I_m  = 0.01 kg m^2 rotor inertias       k_r  = 100     gear ratios
    F_v  = 0.01 N m s/rad viscous friction (URDF damping)
  g = 9.81 m/s^2 (set by smcpin.load_robot).

  Each rotor is a body on its own joint that <mimic>s the link joint it drives with
  multiplier k_r. Motor 1 sits on the base; motor 2 (mass m_m2 and rotor) sits on
  link 1 at joint 2 and spins at qd1 + k_r qd2, which gives the coupling terms
  Im2 (in b11) and k_r Im2 (in b12) of the paper's inertia matrix. Load with
  mimic=True; Pinocchio's M(q) then equals b11, b12, b22 and gravity equals g1, g2.

  The paper applies no torque limit: the effort limits below are far above any torque of
  its experiment (the reference's initial acceleration alone needs about 3e4 N m).

  Frame convention: motion in the x-z plane, gravity along -z, joint axes -y; q = 0 is
  the arm stretched horizontally. The rotors' inertia is only given about their spin
  axis, the only one the planar motion excites.
-->
<robot name="ferrara2007">
  <material name="grey"><color rgba="0.6 0.6 0.65 1"/></material>
  <material name="green"><color rgba="0.2 0.7 0.4 1"/></material>
  <material name="dark"><color rgba="0.2 0.2 0.2 1"/></material>

  <link name="base">
    <visual>
      <geometry><box size="0.25 0.25 0.25"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="1000000" velocity="100"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="1.0"/></geometry>
      <material name="green"/>
    </visual>
  </link>

  <joint name="motor1_rotor_joint" type="revolute">
    <parent link="base"/>
    <child link="motor1_rotor"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1e6" upper="1e6" effort="1000000" velocity="10000"/>
    <mimic joint="joint1" multiplier="100" offset="0"/>
  </joint>

  <link name="motor1_rotor">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-6.2831853" upper="6.2831853" effort="1000000" velocity="100"/>
    <dynamics damping="0.01" friction="0"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="50"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="10" iyz="0" izz="10"/>
    </inertial>
    <visual>
      <origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="1.0"/></geometry>
      <material name="green"/>
    </visual>
  </link>

  <joint name="motor2_rotor_joint" type="revolute">
    <parent link="link1"/>
    <child link="motor2_rotor"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1e6" upper="1e6" effort="1000000" velocity="10000"/>
    <mimic joint="joint2" multiplier="100" offset="0"/>
  </joint>

  <!-- motor 2: its mass m_m2 = 5 kg on the joint-2 axis, its rotor inertia I_m2 -->
  <link name="motor2_rotor">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <!-- the end of link 2: where the paper's 50 kg unknown load is placed by default -->
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
