<?xml version="1.0"?>
<!--
  KUKA KR 5 sixx R650, kinematics and primitive visuals (no meshes; the <visual> blocks are written by
  tools/urdf_visuals.py from the joint chain), written for rpsdt-cosim from the ARTE toolbox DH table
  (standard DH, m and rad):
      d     = [0.335, 0, 0, -0.295, 0, -0.080]
      a     = [0.075, 0.270, 0.090, 0, 0, 0]
      alpha = [-pi/2, 0, pi/2, -pi/2, pi/2, pi],  theta offset -pi/2 on joint 2 (ARTE's zero: arm upright)
  Joint variables here are the KUKA controller's axis angles A1..A6 (what RSI reports), so the published
  limits apply to them directly. Relation to the DH angles: theta = [-A1, A2, A3 - pi/2, A4, A5, A6],
  i.e. ARTE q = [-A1, A2 + pi/2, A3 - pi/2, A4, A5, A6]. At A = 0 the arm is stretched forward horizontally;
  KUKA HOME (0, -90, 90, 0, 0, 0) deg is ARTE q = 0 (upper arm up, forearm forward).
  All link frames are parallel to the base frame at A = 0; each joint origin is a point on its axis.
  Limits: A1 +-170, A2 -190/+45, A3 -119/+165, A4 +-190, A5 +-120, A6 +-358 deg;
  speeds 375, 300, 375, 410, 410, 660 deg/s (KUKA data sheet values as used by ARTE).
  Masses and inertias are plausible estimates (solid cylinders/boxes, 127 kg in total), not KUKA data;
  efforts are placeholders. tests/transfer/test_robot_kinematics.py checks this file against the DH table.
-->
<robot name="kuka_kr5_sixx_r650">
  <material name="kuka_kr5_sixx_r650_paint"><color rgba="0.96 0.5 0.05 1"/></material>
  <!-- fixed base and A1 motor housing -->
  <link name="base_link">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="-0.02 0 0.07" rpy="0 0 0"/>
      <mass value="40"/>
      <inertia ixx="0.290667" ixy="0" ixz="0" iyy="0.365333" iyz="0" izz="0.525333"/>
    </inertial>
  </link>
  <joint name="joint_a1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <!-- -170 .. 170 deg, 375 deg/s -->
    <limit lower="-2.9670597284" upper="2.9670597284" velocity="6.5449846950" effort="400"/>
  </joint>
  <!-- carousel: A1 to A2, A2/A3 motors -->
  <link name="link_1">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.1675" rpy="0 0 0"/>
      <geometry><cylinder radius="0.075" length="0.335"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.0375 0 0.335" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.075" length="0.075"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.075 0 0.335" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.08625" length="0.18"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.02 0 0.22" rpy="0 0 0"/>
      <mass value="33"/>
      <inertia ixx="0.325325" ixy="0" ixz="0" iyy="0.325325" iyz="0" izz="0.27885"/>
    </inertial>
  </link>
  <joint name="joint_a2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.075 0 0.335" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -190 .. 45 deg, 300 deg/s -->
    <limit lower="-3.3161255788" upper="0.7853981634" velocity="5.2359877560" effort="400"/>
  </joint>
  <!-- rocker (upper arm): A2 to A3 -->
  <link name="link_2">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.135 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.06" length="0.27"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.27 0 0" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.069" length="0.144"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.135 0 0" rpy="0 0 0"/>
      <mass value="22"/>
      <inertia ixx="0.0704" ixy="0" ixz="0" iyy="0.23485" iyz="0" izz="0.23485"/>
    </inertial>
  </link>
  <joint name="joint_a3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.27 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -119 .. 165 deg, 375 deg/s -->
    <limit lower="-2.0769418099" upper="2.8797932658" velocity="6.5449846950" effort="200"/>
  </joint>
  <!-- arm: A3 housing, A4-A6 motors -->
  <link name="link_3">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.09"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.05 0 0.09" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.055" length="0.1"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.1 0 0.09" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.06325" length="0.132"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.03 0 0.07" rpy="0 0 0"/>
      <mass value="19"/>
      <inertia ixx="0.0608" ixy="0" ixz="0" iyy="0.107033" iyz="0" izz="0.107033"/>
    </inertial>
  </link>
  <joint name="joint_a4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.1 0 0.09" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <!-- -190 .. 190 deg, 410 deg/s -->
    <limit lower="-3.3161255788" upper="3.3161255788" velocity="7.1558499332" effort="30"/>
  </joint>
  <!-- forearm: A4 to A5 -->
  <link name="link_4">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.0975 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.045" length="0.195"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.195 0 0" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.05175" length="0.108"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.09 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0316667" iyz="0" izz="0.0316667"/>
    </inertial>
  </link>
  <joint name="joint_a5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.195 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -120 .. 120 deg, 410 deg/s -->
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="7.1558499332" effort="30"/>
  </joint>
  <!-- wrist: A5 to A6 -->
  <link name="link_5">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.0325 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.038" length="0.065"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <visual>
      <origin xyz="0.065 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0437" length="0.0912"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.035 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.00535833" ixy="0" ixz="0" iyy="0.00405" iyz="0" izz="0.00535833"/>
    </inertial>
  </link>
  <joint name="joint_a6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.065 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <!-- -358 .. 358 deg, 660 deg/s -->
    <limit lower="-6.2482787221" upper="6.2482787221" velocity="11.5191730632" effort="20"/>
  </joint>
  <!-- flange disc: A6 -->
  <link name="link_6">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.0075 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.032" length="0.015"/></geometry>
      <material name="kuka_kr5_sixx_r650_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.008 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.000421333" iyz="0" izz="0.000421333"/>
    </inertial>
  </link>
  <!-- Mounting flange: z out of the flange face, x up (+z of base) at zero joint angles. Tools and
       sensors are attached by a tool offset Pose in code, not here. -->
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0.015 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
  </joint>
  <link name="flange"/>
</robot>
