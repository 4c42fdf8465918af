<?xml version="1.0"?>
<!--
  A 4-axis SCARA of the Adept 604S class (see robots/scara_604s.toml and docs/plant.md
  for where each number comes from). Units: metres, radians, kilograms.

  Visual shapes are boxes (and one small sphere): TinyRenderer tessellates cylinders
  finely, and each one costs about 3 ms per 582 x 512 frame; collision shapes keep
  the cylinders. TinyRenderer's cost also grows with the filled area, so the visual
  links are slim (40 and 35 mm wide) and the column is drawn only at its top.

  Frame of base_link: origin on the joint-1 axis at the height of the work plane
  (the hand marker's height at mid-stroke of the quill), z up, x along the inner
  link at joint 1 = 0. The hand marker is a red sphere on top of the quill shaft,
  straight above the tool flange, so that a camera above the arm can see it.
-->
<robot name="scara_604s">
  <material name="column_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="arm_grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="arm_dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="marker_red"><color rgba="1 0 0 1"/></material>

  <link name="base_link">
    <inertial><origin xyz="0 0 -0.525"/><mass value="30"/>
      <inertia ixx="0.8" ixy="0" ixz="0" iyy="0.8" iyz="0" izz="0.1"/></inertial>
    <visual><origin xyz="0 0 -0.29"/><geometry><box size="0.07 0.07 0.04"/></geometry>
      <material name="column_grey"/></visual>
    <collision><origin xyz="0 0 -0.525"/><geometry><cylinder radius="0.08" length="0.55"/></geometry></collision>
  </link>

  <!-- joint 1: shoulder, about z, at the top of the column -->
  <joint name="joint1_shoulder" type="revolute">
    <parent link="base_link"/><child link="inner_link"/>
    <origin xyz="0 0 -0.25"/><axis xyz="0 0 1"/>
    <limit lower="-1.8326" upper="1.8326" velocity="6.737" effort="1000"/>
  </joint>
  <link name="inner_link">
    <inertial><origin xyz="0.1625 0 0.03"/><mass value="8"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.09"/></inertial>
    <!-- the arm's visual is split in 6 segments: TinyRenderer's cost follows each triangle's
         screen-space bounding box, and a long box seen at an angle has a large one -->
    <visual><origin xyz="0.00208 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <visual><origin xyz="0.06625 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <visual><origin xyz="0.13042 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <visual><origin xyz="0.19458 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <visual><origin xyz="0.25875 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <visual><origin xyz="0.32292 0 0.03"/><geometry><box size="0.06417 0.04 0.03"/></geometry>
      <material name="arm_grey"/></visual>
    <collision><origin xyz="0.1625 0 0.03"/><geometry><box size="0.325 0.12 0.06"/></geometry></collision>
  </link>

  <!-- joint 2: elbow, about z, 325 mm from joint 1 -->
  <joint name="joint2_elbow" type="revolute">
    <parent link="inner_link"/><child link="outer_link"/>
    <origin xyz="0.325 0 0.06"/><axis xyz="0 0 1"/>
    <limit lower="-2.618" upper="2.618" velocity="12.566" effort="1000"/>
  </joint>
  <link name="outer_link">
    <inertial><origin xyz="0.1375 0 0.03"/><mass value="5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.04"/></inertial>
    <visual><origin xyz="0.00208 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <visual><origin xyz="0.05625 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <visual><origin xyz="0.11042 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <visual><origin xyz="0.16458 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <visual><origin xyz="0.21875 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <visual><origin xyz="0.27292 0 0.03"/><geometry><box size="0.05417 0.035 0.03"/></geometry>
      <material name="arm_dark"/></visual>
    <collision><origin xyz="0.1375 0 0.03"/><geometry><box size="0.275 0.10 0.06"/></geometry></collision>
  </link>

  <!-- joint 3: quill, prismatic, downwards; q3 = 0 puts the marker 105 mm above the work plane -->
  <joint name="joint3_quill" type="prismatic">
    <parent link="outer_link"/><child link="quill"/>
    <origin xyz="0.275 0 0.295"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.21" velocity="1.1" effort="1000"/>
  </joint>
  <link name="quill">
    <inertial><origin xyz="0 0 -0.2"/><mass value="1"/>
      <inertia ixx="0.013" ixy="0" ixz="0" iyy="0.013" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 -0.2"/><geometry><box size="0.024 0.024 0.4"/></geometry>
      <material name="arm_grey"/></visual>
    <collision><origin xyz="0 0 -0.2"/><geometry><cylinder radius="0.012" length="0.4"/></geometry></collision>
  </link>

  <!-- joint 4: wrist roll at the bottom of the quill -->
  <joint name="joint4_roll" type="revolute">
    <parent link="quill"/><child link="tool_flange"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 0 1"/>
    <limit lower="-6.2832" upper="6.2832" velocity="20.94" effort="100"/>
  </joint>
  <link name="tool_flange">
    <inertial><origin xyz="0 0 -0.01"/><mass value="0.5"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0002"/></inertial>
    <visual><origin xyz="0 0 -0.01"/><geometry><box size="0.05 0.05 0.02"/></geometry>
      <material name="arm_dark"/></visual>
    <collision><origin xyz="0 0 -0.01"/><geometry><cylinder radius="0.03" length="0.02"/></geometry></collision>
  </link>

  <!-- the hand marker: a red sphere on top of the quill, straight above the flange axis -->
  <joint name="marker_mount" type="fixed">
    <parent link="quill"/><child link="hand_marker"/>
    <origin xyz="0 0 0"/>
  </joint>
  <link name="hand_marker">
    <inertial><mass value="0.01"/>
      <inertia ixx="0.000001" ixy="0" ixz="0" iyy="0.000001" iyz="0" izz="0.000001"/></inertial>
    <visual><geometry><sphere radius="0.015"/></geometry><material name="marker_red"/></visual>
  </link>
</robot>
