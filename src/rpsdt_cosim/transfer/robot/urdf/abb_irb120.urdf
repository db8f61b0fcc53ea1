<?xml version="1.0"?>
<!--
  ABB IRB 120 (3 kg / 0.58 m), kinematics and primitive visuals (no meshes; the <visual> blocks are written by
  tools/urdf_visuals.py from the joint chain), written for rpsdt-cosim from the joint origins
  of the ROS-Industrial support package (m): j2 z 0.290, j3 z 0.270, j4 z 0.070, j5 x 0.302, j6 x 0.072.
  Joint variables are the ABB controller's axis angles; at zero the upper arm is upright, the forearm
  horizontal forward and the flange faces +x. All link frames are parallel to the base frame at zero.
  Limits: +-165, +-110, -110/+70, +-160, +-120, +-400 deg; speeds 250, 250, 250, 320, 320, 420 deg/s.
  Masses and inertias are plausible estimates (solid cylinders/boxes, 25 kg in total), not ABB data;
  efforts are placeholders. tests/transfer/test_robot_kinematics.py checks this file against the origins.
-->
<robot name="abb_irb120">
  <material name="abb_irb120_paint"><color rgba="0.92 0.92 0.9 1"/></material>
  <!-- fixed base -->
  <link name="base_link">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.096" length="0.08"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="-0.03 0 0.06" rpy="0 0 0"/>
      <mass value="7"/>
      <inertia ixx="0.0273" ixy="0" ixz="0" iyy="0.042" iyz="0" izz="0.0525"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <!-- -165 .. 165 deg, 250 deg/s -->
    <limit lower="-2.8797932658" upper="2.8797932658" velocity="4.3633231300" effort="60"/>
  </joint>
  <!-- axis 1 housing up to axis 2 -->
  <link name="link_1">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.145" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.29"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.29" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.069" length="0.144"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.01935" ixy="0" ixz="0" iyy="0.01935" iyz="0" izz="0.0144"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.29" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -110 .. 110 deg, 250 deg/s -->
    <limit lower="-1.9198621772" upper="1.9198621772" velocity="4.3633231300" effort="60"/>
  </joint>
  <!-- upper arm: axis 2 to axis 3 -->
  <link name="link_2">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.27"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.27" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.05175" length="0.108"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0 0 0.135" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0.042" ixy="0" ixz="0" iyy="0.042" iyz="0" izz="0.009"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.27" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -110 .. 70 deg, 250 deg/s -->
    <limit lower="-1.9198621772" upper="1.2217304764" velocity="4.3633231300" effort="30"/>
  </joint>
  <!-- axis 3 housing, wrist motors -->
  <link name="link_3">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.042" length="0.07"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.07" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0483" length="0.1008"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.03 0 0.04" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0072" ixy="0" ixz="0" iyy="0.0121333" iyz="0" izz="0.0121333"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.07" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <!-- -160 .. 160 deg, 320 deg/s -->
    <limit lower="-2.7925268032" upper="2.7925268032" velocity="5.5850536064" effort="8"/>
  </joint>
  <!-- forearm: axis 4 to axis 5 -->
  <link name="link_4">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.151 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.035" length="0.302"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <visual>
      <origin xyz="0.302 0 0" rpy="-1.570796327 0 0"/>
      <geometry><cylinder radius="0.04025" length="0.084"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.0140208" iyz="0" izz="0.0140208"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.302 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- -120 .. 120 deg, 320 deg/s -->
    <limit lower="-2.0943951024" upper="2.0943951024" velocity="5.5850536064" effort="8"/>
  </joint>
  <!-- wrist: axis 5 to axis 6 -->
  <link name="link_5">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <visual>
      <origin xyz="0.036 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.03" length="0.072"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <visual>
      <origin xyz="0.072 0 0" rpy="0 1.570796327 0"/>
      <geometry><cylinder radius="0.0345" length="0.072"/></geometry>
      <material name="abb_irb120_paint"/>
    </visual>
    <!-- visual: end -->
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00134333" ixy="0" ixz="0" iyy="0.00098" iyz="0" izz="0.00134333"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.072 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <!-- -400 .. 400 deg, 420 deg/s -->
    <limit lower="-6.9813170080" upper="6.9813170080" velocity="7.3303828584" effort="5"/>
  </joint>
  <!-- flange disc: axis 6 -->
  <link name="link_6">
    <!-- visual: begin (tools/urdf_visuals.py) -->
    <!-- visual: end -->
    <inertial>
      <origin xyz="-0.006 0 0" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.00018" ixy="0" ixz="0" iyy="9.48e-05" iyz="0" izz="9.48e-05"/>
    </inertial>
  </link>
  <!-- Mounting flange: z out of the flange face, x up (+z of base) at zero joint angles. Tools and
       sensors are attached by a tool offset Pose in code, not here. -->
  <joint name="flange_joint" type="fixed">
    <parent link="link_6"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="3.141592653589793 -1.5707963267948966 0"/>
  </joint>
  <link name="flange"/>
</robot>
