<?xml version="1.0"?>
<!-- A parallel gripper on a wrist: two fingers slide apart (prismatic), the right one declared as
     a mimic of the left. The importer makes every joint an independent coordinate and warns
     about the mimic. Names with '-' and a leading digit are sanitized. Fixed base. -->
<robot name="mimic-gripper">
  <link name="mount">
    <inertial>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0015"/>
    </inertial>
  </link>
  <joint name="wrist-roll" type="continuous">
    <parent link="mount"/>
    <child link="palm"/>
    <origin xyz="0 0 0.05"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="palm">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0.25"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0005"/>
    </inertial>
  </link>
  <joint name="finger-left" type="prismatic">
    <parent link="palm"/>
    <child link="1st_finger"/>
    <origin xyz="0 0.01 0.06"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <link name="1st_finger">
    <inertial>
      <origin xyz="0 0.005 0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.000012" iyz="0" izz="0.000004"/>
    </inertial>
  </link>
  <joint name="finger-right" type="prismatic">
    <parent link="palm"/>
    <child link="2nd_finger"/>
    <origin xyz="0 -0.01 0.06" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="finger-left" multiplier="1" offset="0"/>
  </joint>
  <link name="2nd_finger">
    <inertial>
      <origin xyz="0 0.005 0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.000012" iyz="0" izz="0.000004"/>
    </inertial>
  </link>
</robot>
