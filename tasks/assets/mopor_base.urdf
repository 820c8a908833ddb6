<?xml version="1.0"?>
<!-- Holonomic mobile base with a head-height RGB-D camera mount (mopor-maniskill, MIT).
     Virtual joints x, y (prismatic) and yaw (continuous) under a fixed root. -->
<robot name="mopor_base">
  <link name="root">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="base_x_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="base_y_link">
    <inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.3"/><mass value="20"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <visual><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.22" length="0.3"/></geometry>
      <material name="base_grey"><color rgba="0.25 0.27 0.3 1"/></material></visual>
    <visual><origin xyz="0 0 0.8"/><geometry><cylinder radius="0.05" length="0.9"/></geometry>
      <material name="mast_grey"><color rgba="0.6 0.6 0.65 1"/></material></visual>
    <visual><origin xyz="0.15 0 0.36"/><geometry><box size="0.08 0.2 0.04"/></geometry>
      <material name="front_mark"><color rgba="0.9 0.4 0.1 1"/></material></visual>
    <collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.22" length="0.4"/></geometry></collision>
  </link>
  <link name="camera_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><box size="0.06 0.14 0.05"/></geometry>
      <material name="cam_black"><color rgba="0.05 0.05 0.05 1"/></material></visual>
  </link>
  <link name="hold_link">
    <inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="root_x_axis_joint" type="prismatic">
    <parent link="root"/><child link="base_x_link"/><axis xyz="1 0 0"/>
    <limit effort="1000" lower="-100" upper="100" velocity="2.0"/>
  </joint>
  <joint name="root_y_axis_joint" type="prismatic">
    <parent link="base_x_link"/><child link="base_y_link"/><axis xyz="0 1 0"/>
    <limit effort="1000" lower="-100" upper="100" velocity="2.0"/>
  </joint>
  <joint name="root_z_rotation_joint" type="continuous">
    <parent link="base_y_link"/><child link="base_link"/><axis xyz="0 0 1"/>
    <limit effort="1000" velocity="3.0"/>
  </joint>
  <!-- camera 1.3 m above the floor, pitched 25 degrees down -->
  <joint name="camera_joint" type="fixed">
    <parent link="base_link"/><child link="camera_link"/>
    <origin xyz="0.05 0 1.3" rpy="0 0.4363 0"/>
  </joint>
  <!-- where a held object is carried: in front of the mast at chest height -->
  <joint name="hold_joint" type="fixed">
    <parent link="base_link"/><child link="hold_link"/>
    <origin xyz="0.35 0 0.9" rpy="0 0 0"/>
  </joint>
</robot>
