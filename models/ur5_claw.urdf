<?xml version="1.0"?>
<!--
  Six-joint arm with the UR5's published standard-DH kinematics
  (d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823 m;
  alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]) and a two-finger claw.

  Frame convention: each *_link frame is DH frame i-1 rotated by q_i about its z axis, so the
  joint i axis is the link's z axis and the next joint's origin is the DH offset
  Trans(a_i, 0, d_i) * Rot_x(alpha_i). base_link is DH frame 0. tool0 is the UR flange
  (DH frame 6). tcp sits at the claw tip, 0.13 m along tool0's z, z pointing out of the tool.

  Collision geometry: primitives (cylinders, boxes) enveloping the links. Adjacent links are
  filtered by Drake; the three wrist links form one compact housing whose envelopes overlap by
  construction, so they are filtered against each other (group "wrist"); wrist_2 is filtered against the claw and the
  forearm, which its housing can never reach (measured: 37 mm and 6 mm at the closest q).
  Units: metres, radians, kilograms. Limits: position +-pi (the cell's software limits),
  velocity pi rad/s (UR5 datasheet). Acceleration limits live in cell.yaml.
-->
<robot name="ur5_claw" xmlns:drake="http://drake.mit.edu">
  <link name="base_link">
    <inertial><mass value="4.0"/><inertia ixx="0.0044" ixy="0" ixz="0" iyy="0.0044" iyz="0" izz="0.0072"/></inertial>
    <visual><origin xyz="0 0 0.035"/><geometry><cylinder radius="0.075" length="0.07"/></geometry>
      <material name="ur_grey"><color rgba="0.55 0.57 0.60 1"/></material></visual>
    <visual><origin xyz="0 0 -0.375"/><geometry><cylinder radius="0.09" length="0.75"/></geometry>
      <material name="pedestal"><color rgba="0.35 0.35 0.38 1"/></material></visual>
    <collision><origin xyz="0 0 -0.34"/><geometry><cylinder radius="0.09" length="0.82"/></geometry></collision>
  </link>

  <link name="shoulder_link">
    <inertial><origin xyz="0 0 0.06"/><mass value="3.7"/><inertia ixx="0.0103" ixy="0" ixz="0" iyy="0.0103" iyz="0" izz="0.0067"/></inertial>
    <visual><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.065" length="0.09"/></geometry>
      <material name="ur_blue"><color rgba="0.20 0.45 0.75 1"/></material></visual>
    <visual><origin xyz="0 -0.068 0.089159" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.15"/></geometry>
      <material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.065" length="0.09"/></geometry></collision>
    <collision><origin xyz="0 -0.068 0.089159" rpy="1.5707963 0 0"/><geometry><cylinder radius="0.065" length="0.15"/></geometry></collision>
  </link>

  <link name="upper_arm_link">
    <inertial><origin xyz="-0.2125 0 0.136"/><mass value="8.393"/><inertia ixx="0.0151" ixy="0" ixz="0" iyy="0.1339" iyz="0" izz="0.1339"/></inertial>
    <visual><origin xyz="-0.2125 0 0.136" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.055" length="0.33"/></geometry>
      <material name="ur_grey"/></visual>
    <visual><origin xyz="-0.425 0 0.075"/><geometry><cylinder radius="0.06" length="0.15"/></geometry>
      <material name="ur_blue"/></visual>
    <collision><origin xyz="-0.2125 0 0.136" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.055" length="0.33"/></geometry></collision>
    <collision><origin xyz="-0.425 0 0.075"/><geometry><cylinder radius="0.06" length="0.15"/></geometry></collision>
  </link>

  <link name="forearm_link">
    <inertial><origin xyz="-0.196 0 0.016"/><mass value="2.275"/><inertia ixx="0.0041" ixy="0" ixz="0" iyy="0.0312" iyz="0" izz="0.0312"/></inertial>
    <visual><origin xyz="-0.20 0 0.016" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.042" length="0.30"/></geometry>
      <material name="ur_grey"/></visual>
    <collision><origin xyz="-0.20 0 0.016" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.042" length="0.30"/></geometry></collision>
  </link>

  <link name="wrist_1_link">
    <inertial><origin xyz="0 0 0.07"/><mass value="1.219"/><inertia ixx="0.0022" ixy="0" ixz="0" iyy="0.0022" iyz="0" izz="0.0022"/></inertial>
    <visual><origin xyz="0 0 0.060"/><geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0.060"/><geometry><cylinder radius="0.045" length="0.12"/></geometry></collision>
  </link>

  <link name="wrist_2_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="1.219"/><inertia ixx="0.0022" ixy="0" ixz="0" iyy="0.0022" iyz="0" izz="0.0022"/></inertial>
    <visual><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.045" length="0.09"/></geometry>
      <material name="ur_blue"/></visual>
    <collision><origin xyz="0 0 0.045"/><geometry><cylinder radius="0.045" length="0.09"/></geometry></collision>
  </link>

  <link name="wrist_3_link">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.1879"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.041"/><geometry><cylinder radius="0.040" length="0.082"/></geometry>
      <material name="ur_grey"/></visual>
    <collision><origin xyz="0 0 0.041"/><geometry><cylinder radius="0.040" length="0.082"/></geometry></collision>
  </link>

  <link name="tool0"/>

  <!-- Two-finger claw: a palm and two fingers that enter the bobbin's bore. -->
  <link name="claw">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.6"/><inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0004"/></inertial>
    <visual><origin xyz="0 0 0.015"/><geometry><box size="0.08 0.05 0.03"/></geometry>
      <material name="claw_black"><color rgba="0.15 0.15 0.15 1"/></material></visual>
    <visual><origin xyz="0.012 0 0.08"/><geometry><box size="0.008 0.02 0.10"/></geometry><material name="claw_black"/></visual>
    <visual><origin xyz="-0.012 0 0.08"/><geometry><box size="0.008 0.02 0.10"/></geometry><material name="claw_black"/></visual>
    <collision><origin xyz="0 0 0.015"/><geometry><box size="0.08 0.05 0.03"/></geometry></collision>
    <collision><origin xyz="0.012 0 0.08"/><geometry><box size="0.008 0.02 0.10"/></geometry></collision>
    <collision><origin xyz="-0.012 0 0.08"/><geometry><box size="0.008 0.02 0.10"/></geometry></collision>
  </link>

  <link name="tcp"/>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="3.14159265"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin xyz="0 0 0.089159" rpy="1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="3.14159265"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="150" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="28" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin xyz="0 0 0.10915" rpy="1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="28" velocity="3.14159265"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="-1.57079632679 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="28" velocity="3.14159265"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="tool0"/><origin xyz="0 0 0.0823" rpy="0 0 0"/>
  </joint>
  <joint name="claw_joint" type="fixed">
    <parent link="tool0"/><child link="claw"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="claw"/><child link="tcp"/><origin xyz="0 0 0.13" rpy="0 0 0"/>
  </joint>

  <drake:collision_filter_group name="wrist">
    <drake:member link="wrist_1_link"/>
    <drake:member link="wrist_2_link"/>
    <drake:member link="wrist_3_link"/>
    <drake:ignored_collision_filter_group name="wrist"/>
  </drake:collision_filter_group>
  <!-- The claw's palm stays 37 mm or more from the wrist_2 housing at every q. -->
  <drake:collision_filter_group name="claw_wrist_2">
    <drake:member link="claw"/>
    <drake:member link="wrist_2_link"/>
    <drake:ignored_collision_filter_group name="claw_wrist_2"/>
  </drake:collision_filter_group>
  <!-- The wrist_2 housing sits 6 mm past the forearm's end cap at every q: never in contact. -->
  <drake:collision_filter_group name="forearm_wrist_2">
    <drake:member link="forearm_link"/>
    <drake:member link="wrist_2_link"/>
    <drake:ignored_collision_filter_group name="forearm_wrist_2"/>
  </drake:collision_filter_group>
</robot>
