<?xml version="1.0"?>
<!-- A 4-joint arm with every 1-DoF joint type Pinocchio makes of a URDF: continuous
     (q stores cos, sin; nq 2, nv 1), revolute and prismatic. Used by tests/test_joint_types.py. -->
<robot name="mixed_joints">
  <link name="base_link">
    <inertial><origin xyz="0 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.05 0 0.1"/><mass value="1.5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0.03 0.02"/><mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="j1_continuous" type="continuous">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="100" velocity="10"/>
  </joint>
  <joint name="j2_revolute" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="10"/>
  </joint>
  <joint name="j3_prismatic" type="prismatic">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="200" velocity="2"/>
  </joint>
  <joint name="j4_continuous" type="continuous">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.1 0 0"/><axis xyz="1 0 0"/>
    <limit effort="50" velocity="10"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link4"/><child link="tool"/><origin xyz="0 0.05 0"/>
  </joint>
</robot>
