<?xml version="1.0"?>
<!-- A revolute base with a radial slide: a hand that turns about z and runs out along x, 0 to 0.5 m. -->
<robot name="slide_arm">
  <link name="base_link">
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.06" length="0.1"/></geometry></collision>
  </link>
  <link name="boom">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.3 0 0"/><geometry><box size="0.6 0.04 0.04"/></geometry></collision>
  </link>
  <link name="hand">
    <inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.05"/><geometry><box size="0.05 0.05 0.1"/></geometry></collision>
  </link>
  <link name="tip"/>
  <joint name="turn" type="revolute">
    <parent link="base_link"/><child link="boom"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="1.5" effort="10"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="boom"/><child link="hand"/><origin xyz="0.1 0 -0.03"/><axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.5" velocity="0.5" effort="10"/>
  </joint>
  <joint name="tip_joint" type="fixed"><parent link="hand"/><child link="tip"/><origin xyz="0 0 -0.1"/></joint>
</robot>
