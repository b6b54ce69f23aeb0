<?xml version="1.0"?>
<!-- A planar double pendulum swinging about y, with the numbers of models/double_pendulum.json
     (so the import can be checked against that hand-written model). Fixed base. -->
<robot name="double_pendulum">
  <link name="ground">
    <inertial>
      <mass value="1.0"/>
      <inertia ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/>
    </inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.35 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.08" iyz="0" izz="0.08"/>
    </inertial>
    <visual>
      <origin xyz="0.35 0 0" rpy="0 1.5707963 0"/>
      <geometry><cylinder radius="0.02" length="0.7"/></geometry>
    </visual>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.25 0 0" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/>
    </inertial>
    <collision>
      <geometry><mesh filename="package://pendulum/meshes/link2.stl"/></geometry>
    </collision>
  </link>
  <joint name="q1" type="continuous">
    <parent link="ground"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.7 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="10" velocity="8"/>
  </joint>
</robot>
