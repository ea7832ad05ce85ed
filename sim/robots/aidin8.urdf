<?xml version="1.0"?>
<!-- aidin8: generated from a parametric description; masses in kg, lengths in m. -->
<robot name="aidin8">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="36.0"/>
      <inertia ixx="0.31200" ixy="0" ixz="0" iyy="1.99680" iyz="0" izz="2.15520"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><box size="0.8 0.28 0.16"/></geometry></collision>
  </link>
  <joint name="FL_scap" type="revolute">
    <parent link="base"/><child link="FL_scap"/>
    <origin xyz="0.3800 0.1000 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FL_scap">
    <inertial><origin xyz="0 0.0600 0"/><mass value="1.5"/>
      <inertia ixx="0.001875" ixy="0" ixz="0" iyy="0.002738" iyz="0" izz="0.002738"/></inertial>
  </link>
  <joint name="FL_hip" type="revolute">
    <parent link="FL_scap"/><child link="FL_thigh"/>
    <origin xyz="0 0.1200 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="2.6" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FL_thigh">
    <inertial><origin xyz="0 0 -0.1750"/><mass value="3.0"/>
      <inertia ixx="0.031825" ixy="0" ixz="0" iyy="0.031825" iyz="0" izz="0.002400"/></inertial>
    <collision><origin xyz="0 0 -0.1750"/><geometry><capsule radius="0.0400" length="0.2700"/></geometry></collision>
  </link>
  <joint name="FL_knee" type="revolute">
    <parent link="FL_thigh"/><child link="FL_shank"/>
    <origin xyz="0 0 -0.3500"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="-0.2" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FL_shank">
    <inertial><origin xyz="0 0 -0.1925"/><mass value="1.5"/>
      <inertia ixx="0.015650" ixy="0" ixz="0" iyy="0.015650" iyz="0" izz="0.000675"/></inertial>
    <collision><origin xyz="0 0 -0.1600"/><geometry><capsule radius="0.0300" length="0.2600"/></geometry></collision>
    <collision><origin xyz="0 0 -0.3500"/><geometry><sphere radius="0.0300"/></geometry></collision>
  </link>
  <joint name="FR_scap" type="revolute">
    <parent link="base"/><child link="FR_scap"/>
    <origin xyz="0.3800 -0.1000 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FR_scap">
    <inertial><origin xyz="0 -0.0600 0"/><mass value="1.5"/>
      <inertia ixx="0.001875" ixy="0" ixz="0" iyy="0.002738" iyz="0" izz="0.002738"/></inertial>
  </link>
  <joint name="FR_hip" type="revolute">
    <parent link="FR_scap"/><child link="FR_thigh"/>
    <origin xyz="0 -0.1200 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.8" upper="2.6" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FR_thigh">
    <inertial><origin xyz="0 0 -0.1750"/><mass value="3.0"/>
      <inertia ixx="0.031825" ixy="0" ixz="0" iyy="0.031825" iyz="0" izz="0.002400"/></inertial>
    <collision><origin xyz="0 0 -0.1750"/><geometry><capsule radius="0.0400" length="0.2700"/></geometry></collision>
  </link>
  <joint name="FR_knee" type="revolute">
    <parent link="FR_thigh"/><child link="FR_shank"/>
    <origin xyz="0 0 -0.3500"/><axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="-0.2" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="FR_shank">
    <inertial><origin xyz="0 0 -0.1925"/><mass value="1.5"/>
      <inertia ixx="0.015650" ixy="0" ixz="0" iyy="0.015650" iyz="0" izz="0.000675"/></inertial>
    <collision><origin xyz="0 0 -0.1600"/><geometry><capsule radius="0.0300" length="0.2600"/></geometry></collision>
    <collision><origin xyz="0 0 -0.3500"/><geometry><sphere radius="0.0300"/></geometry></collision>
  </link>
  <joint name="HL_scap" type="revolute">
    <parent link="base"/><child link="HL_scap"/>
    <origin xyz="-0.3800 0.1000 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HL_scap">
    <inertial><origin xyz="0 0.0600 0"/><mass value="1.5"/>
      <inertia ixx="0.001875" ixy="0" ixz="0" iyy="0.002738" iyz="0" izz="0.002738"/></inertial>
  </link>
  <joint name="HL_hip" type="revolute">
    <parent link="HL_scap"/><child link="HL_thigh"/>
    <origin xyz="0 0.1200 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="1.8" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HL_thigh">
    <inertial><origin xyz="0 0 -0.1750"/><mass value="3.0"/>
      <inertia ixx="0.031825" ixy="0" ixz="0" iyy="0.031825" iyz="0" izz="0.002400"/></inertial>
    <collision><origin xyz="0 0 -0.1750"/><geometry><capsule radius="0.0400" length="0.2700"/></geometry></collision>
  </link>
  <joint name="HL_knee" type="revolute">
    <parent link="HL_thigh"/><child link="HL_shank"/>
    <origin xyz="0 0 -0.3500"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="2.8" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HL_shank">
    <inertial><origin xyz="0 0 -0.1925"/><mass value="1.5"/>
      <inertia ixx="0.015650" ixy="0" ixz="0" iyy="0.015650" iyz="0" izz="0.000675"/></inertial>
    <collision><origin xyz="0 0 -0.1600"/><geometry><capsule radius="0.0300" length="0.2600"/></geometry></collision>
    <collision><origin xyz="0 0 -0.3500"/><geometry><sphere radius="0.0300"/></geometry></collision>
  </link>
  <joint name="HR_scap" type="revolute">
    <parent link="base"/><child link="HR_scap"/>
    <origin xyz="-0.3800 -0.1000 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.7" upper="0.7" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HR_scap">
    <inertial><origin xyz="0 -0.0600 0"/><mass value="1.5"/>
      <inertia ixx="0.001875" ixy="0" ixz="0" iyy="0.002738" iyz="0" izz="0.002738"/></inertial>
  </link>
  <joint name="HR_hip" type="revolute">
    <parent link="HR_scap"/><child link="HR_thigh"/>
    <origin xyz="0 -0.1200 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="1.8" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HR_thigh">
    <inertial><origin xyz="0 0 -0.1750"/><mass value="3.0"/>
      <inertia ixx="0.031825" ixy="0" ixz="0" iyy="0.031825" iyz="0" izz="0.002400"/></inertial>
    <collision><origin xyz="0 0 -0.1750"/><geometry><capsule radius="0.0400" length="0.2700"/></geometry></collision>
  </link>
  <joint name="HR_knee" type="revolute">
    <parent link="HR_thigh"/><child link="HR_shank"/>
    <origin xyz="0 0 -0.3500"/><axis xyz="0 1 0"/>
    <limit lower="0.2" upper="2.8" effort="89.8" velocity="10.0"/>
  </joint>
  <link name="HR_shank">
    <inertial><origin xyz="0 0 -0.1925"/><mass value="1.5"/>
      <inertia ixx="0.015650" ixy="0" ixz="0" iyy="0.015650" iyz="0" izz="0.000675"/></inertial>
    <collision><origin xyz="0 0 -0.1600"/><geometry><capsule radius="0.0300" length="0.2600"/></geometry></collision>
    <collision><origin xyz="0 0 -0.3500"/><geometry><sphere radius="0.0300"/></geometry></collision>
  </link>
</robot>
