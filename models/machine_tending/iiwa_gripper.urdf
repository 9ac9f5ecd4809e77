<?xml version="1.0"?>
<!-- A 7-joint arm with the kinematics of the KUKA LBR iiwa 14 R820 as its maker publishes them
     (joint offsets 0.36, 0.42, 0.40 and 0.126 m to the flange; axes z y z y z y z; limits +-170,
     +-120, +-170, +-120, +-170, +-120, +-175 deg; velocities 85, 85, 100, 75, 130, 135, 135 deg/s),
     with collision geometry of primitives enveloping each link, and a parallel gripper whose
     TCP frame sits between its finger tips, z out of the tool. Frames: base_link is W. -->
<robot name="iiwa_gripper">
  <link name="base_link">
    <inertial><mass value="5.0"/><origin xyz="0 0 0.08"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.09" length="0.15"/></geometry><material name="iiwa_grey"><color rgba="0.45 0.47 0.50 1"/></material></visual>
    <collision><origin xyz="0 0 0.075"/><geometry><cylinder radius="0.09" length="0.15"/></geometry></collision>
  </link>
  <link name="link_1">
    <inertial><mass value="2.7"/><origin xyz="0 0 0.1013"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1013"/><geometry><cylinder radius="0.075" length="0.1625"/></geometry><material name="iiwa_orange"><color rgba="0.95 0.45 0.08 1"/></material></visual>
    <collision><origin xyz="0 0 0.1013"/><geometry><cylinder radius="0.075" length="0.1625"/></geometry></collision>
  </link>
  <joint name="joint_a1" type="revolute">
    <parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="100" velocity="1.48352986"/>
  </joint>
  <link name="link_2">
    <inertial><mass value="2.4"/><origin xyz="0 0 0.1022"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1022"/><geometry><cylinder radius="0.07" length="0.1645"/></geometry><material name="iiwa_white"><color rgba="0.88 0.88 0.86 1"/></material></visual>
    <collision><origin xyz="0 0 0.1022"/><geometry><cylinder radius="0.07" length="0.1645"/></geometry></collision>
  </link>
  <joint name="joint_a2" type="revolute">
    <parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.09439510" upper="2.09439510" effort="100" velocity="1.48352986"/>
  </joint>
  <link name="link_3">
    <inertial><mass value="2.1"/><origin xyz="0 0 0.1077"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1077"/><geometry><cylinder radius="0.065" length="0.1755"/></geometry><material name="iiwa_orange"><color rgba="0.95 0.45 0.08 1"/></material></visual>
    <collision><origin xyz="0 0 0.1077"/><geometry><cylinder radius="0.065" length="0.1755"/></geometry></collision>
  </link>
  <joint name="joint_a3" type="revolute">
    <parent link="link_2"/><child link="link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="100" velocity="1.74532925"/>
  </joint>
  <link name="link_4">
    <inertial><mass value="1.8"/><origin xyz="0 0 0.0922"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0922"/><geometry><cylinder radius="0.062" length="0.1445"/></geometry><material name="iiwa_white"><color rgba="0.88 0.88 0.86 1"/></material></visual>
    <collision><origin xyz="0 0 0.0922"/><geometry><cylinder radius="0.062" length="0.1445"/></geometry></collision>
  </link>
  <joint name="joint_a4" type="revolute">
    <parent link="link_3"/><child link="link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.09439510" upper="2.09439510" effort="100" velocity="1.30899694"/>
  </joint>
  <link name="link_5">
    <inertial><mass value="1.5"/><origin xyz="0 0 0.1077"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.1077"/><geometry><cylinder radius="0.058" length="0.1755"/></geometry><material name="iiwa_orange"><color rgba="0.95 0.45 0.08 1"/></material></visual>
    <collision><origin xyz="0 0 0.1077"/><geometry><cylinder radius="0.058" length="0.1755"/></geometry></collision>
  </link>
  <joint name="joint_a5" type="revolute">
    <parent link="link_4"/><child link="link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="100" velocity="2.26892803"/>
  </joint>
  <link name="link_6">
    <inertial><mass value="1.2"/><origin xyz="0 0 0.0405"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0405"/><geometry><cylinder radius="0.055" length="0.0410"/></geometry><material name="iiwa_white"><color rgba="0.88 0.88 0.86 1"/></material></visual>
    <collision><origin xyz="0 0 0.0405"/><geometry><cylinder radius="0.055" length="0.0410"/></geometry></collision>
  </link>
  <joint name="joint_a6" type="revolute">
    <parent link="link_5"/><child link="link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.09439510" upper="2.09439510" effort="100" velocity="2.35619449"/>
  </joint>
  <link name="link_7">
    <inertial><mass value="0.9"/><origin xyz="0 0 0.0225"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.045" length="0.0300"/></geometry><material name="iiwa_orange"><color rgba="0.95 0.45 0.08 1"/></material></visual>
    <collision><origin xyz="0 0 0.0225"/><geometry><cylinder radius="0.045" length="0.0300"/></geometry></collision>
  </link>
  <joint name="joint_a7" type="revolute">
    <parent link="link_6"/><child link="link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.05432619" upper="3.05432619" effort="100" velocity="2.35619449"/>
  </joint>
  <link name="gripper">
    <inertial><mass value="0.8"/><origin xyz="0 0 0.04"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.025"/><geometry><box size="0.09 0.06 0.05"/></geometry><material name="gripper_dark"><color rgba="0.20 0.21 0.23 1"/></material></visual>
    <collision><origin xyz="0 0 0.025"/><geometry><box size="0.09 0.06 0.05"/></geometry></collision>
    <visual><origin xyz="0.032 0 0.09"/><geometry><box size="0.012 0.03 0.08"/></geometry><material name="gripper_dark"><color rgba="0.20 0.21 0.23 1"/></material></visual>
    <collision><origin xyz="0.032 0 0.09"/><geometry><box size="0.012 0.03 0.08"/></geometry></collision>
    <visual><origin xyz="-0.032 0 0.09"/><geometry><box size="0.012 0.03 0.08"/></geometry><material name="gripper_dark"><color rgba="0.20 0.21 0.23 1"/></material></visual>
    <collision><origin xyz="-0.032 0 0.09"/><geometry><box size="0.012 0.03 0.08"/></geometry></collision>
  </link>
  <joint name="flange" type="fixed"><parent link="link_7"/><child link="gripper"/><origin xyz="0 0 0.045" rpy="0 0 0"/></joint>
  <link name="tcp"/>
  <joint name="tcp_joint" type="fixed"><parent link="gripper"/><child link="tcp"/><origin xyz="0 0 0.13" rpy="0 0 0"/></joint>
</robot>
