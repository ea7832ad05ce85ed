<?xml version="1.0"?>
<!-- mini12: generated from a parametric description; masses in kg, lengths in m. -->
<robot name="mini12">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="7.2"/>
      <inertia ixx="0.01560" ixy="0" ixz="0" iyy="0.09984" iyz="0" izz="0.10776"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.4 0.14 0.08"/></geometry></collision>
  </link>
  <joint name="FL_scap" type="revolute">
    <parent link="base"/><child link="FL_scap"/>
    <origin xyz="0.1900 0.0500 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FL_scap">
    <inertial><origin xyz="0 0.0300 0"/><mass value="0.3"/>
      <inertia ixx="0.000094" ixy="0" ixz="0" iyy="0.000137" iyz="0" izz="0.000137"/></inertial>
  </link>
  <joint name="FL_hip" type="revolute">
    <parent link="FL_scap"/><child link="FL_thigh"/>
    <origin xyz="0 0.0600 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="2.6" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FL_thigh">
    <inertial><origin xyz="0 0 -0.0875"/><mass value="0.6"/>
      <inertia ixx="0.001591" ixy="0" ixz="0" iyy="0.001591" iyz="0" izz="0.000120"/></inertial>
    <collision><origin xyz="0 0 -0.0875"/><geometry><capsule radius="0.0200" length="0.1350"/></geometry></collision>
  </link>
  <joint name="FL_knee" type="revolute">
    <parent link="FL_thigh"/><child link="FL_shank"/>
    <origin xyz="0 0 -0.1750"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="-0.2" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FL_shank">
    <inertial><origin xyz="0 0 -0.0963"/><mass value="0.3"/>
      <inertia ixx="0.000782" ixy="0" ixz="0" iyy="0.000782" iyz="0" izz="0.000034"/></inertial>
    <collision><origin xyz="0 0 -0.0800"/><geometry><capsule radius="0.0150" length="0.1300"/></geometry></collision>
    <collision><origin xyz="0 0 -0.1750"/><geometry><sphere radius="0.0150"/></geometry></collision>
  </link>
  <joint name="FR_scap" type="revolute">
    <parent link="base"/><child link="FR_scap"/>
    <origin xyz="0.1900 -0.0500 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FR_scap">
    <inertial><origin xyz="0 -0.0300 0"/><mass value="0.3"/>
      <inertia ixx="0.000094" ixy="0" ixz="0" iyy="0.000137" iyz="0" izz="0.000137"/></inertial>
  </link>
  <joint name="FR_hip" type="revolute">
    <parent link="FR_scap"/><child link="FR_thigh"/>
    <origin xyz="0 -0.0600 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="2.6" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FR_thigh">
    <inertial><origin xyz="0 0 -0.0875"/><mass value="0.6"/>
      <inertia ixx="0.001591" ixy="0" ixz="0" iyy="0.001591" iyz="0" izz="0.000120"/></inertial>
    <collision><origin xyz="0 0 -0.0875"/><geometry><capsule radius="0.0200" length="0.1350"/></geometry></collision>
  </link>
  <joint name="FR_knee" type="revolute">
    <parent link="FR_thigh"/><child link="FR_shank"/>
    <origin xyz="0 0 -0.1750"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="-0.2" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="FR_shank">
    <inertial><origin xyz="0 0 -0.0963"/><mass value="0.3"/>
      <inertia ixx="0.000782" ixy="0" ixz="0" iyy="0.000782" iyz="0" izz="0.000034"/></inertial>
    <collision><origin xyz="0 0 -0.0800"/><geometry><capsule radius="0.0150" length="0.1300"/></geometry></collision>
    <collision><origin xyz="0 0 -0.1750"/><geometry><sphere radius="0.0150"/></geometry></collision>
  </link>
  <joint name="HL_scap" type="revolute">
    <parent link="base"/><child link="HL_scap"/>
    <origin xyz="-0.1900 0.0500 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HL_scap">
    <inertial><origin xyz="0 0.0300 0"/><mass value="0.3"/>
      <inertia ixx="0.000094" ixy="0" ixz="0" iyy="0.000137" iyz="0" izz="0.000137"/></inertial>
  </link>
  <joint name="HL_hip" type="revolute">
    <parent link="HL_scap"/><child link="HL_thigh"/>
    <origin xyz="0 0.0600 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="1.8" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HL_thigh">
    <inertial><origin xyz="0 0 -0.0875"/><mass value="0.6"/>
      <inertia ixx="0.001591" ixy="0" ixz="0" iyy="0.001591" iyz="0" izz="0.000120"/></inertial>
    <collision><origin xyz="0 0 -0.0875"/><geometry><capsule radius="0.0200" length="0.1350"/></geometry></collision>
  </link>
  <joint name="HL_knee" type="revolute">
    <parent link="HL_thigh"/><child link="HL_shank"/>
    <origin xyz="0 0 -0.1750"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="2.8" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HL_shank">
    <inertial><origin xyz="0 0 -0.0963"/><mass value="0.3"/>
      <inertia ixx="0.000782" ixy="0" ixz="0" iyy="0.000782" iyz="0" izz="0.000034"/></inertial>
    <collision><origin xyz="0 0 -0.0800"/><geometry><capsule radius="0.0150" length="0.1300"/></geometry></collision>
    <collision><origin xyz="0 0 -0.1750"/><geometry><sphere radius="0.0150"/></geometry></collision>
  </link>
  <joint name="HR_scap" type="revolute">
    <parent link="base"/><child link="HR_scap"/>
    <origin xyz="-0.1900 -0.0500 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HR_scap">
    <inertial><origin xyz="0 -0.0300 0"/><mass value="0.3"/>
      <inertia ixx="0.000094" ixy="0" ixz="0" iyy="0.000137" iyz="0" izz="0.000137"/></inertial>
  </link>
  <joint name="HR_hip" type="revolute">
    <parent link="HR_scap"/><child link="HR_thigh"/>
    <origin xyz="0 -0.0600 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="1.8" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HR_thigh">
    <inertial><origin xyz="0 0 -0.0875"/><mass value="0.6"/>
      <inertia ixx="0.001591" ixy="0" ixz="0" iyy="0.001591" iyz="0" izz="0.000120"/></inertial>
    <collision><origin xyz="0 0 -0.0875"/><geometry><capsule radius="0.0200" length="0.1350"/></geometry></collision>
  </link>
  <joint name="HR_knee" type="revolute">
    <parent link="HR_thigh"/><child link="HR_shank"/>
    <origin xyz="0 0 -0.1750"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="2.8" effort="20.0" velocity="20.0"/>
  </joint>
  <link name="HR_shank">
    <inertial><origin xyz="0 0 -0.0963"/><mass value="0.3"/>
      <inertia ixx="0.000782" ixy="0" ixz="0" iyy="0.000782" iyz="0" izz="0.000034"/></inertial>
    <collision><origin xyz="0 0 -0.0800"/><geometry><capsule radius="0.0150" length="0.1300"/></geometry></collision>
    <collision><origin xyz="0 0 -0.1750"/><geometry><sphere radius="0.0150"/></geometry></collision>
  </link>
</robot>
