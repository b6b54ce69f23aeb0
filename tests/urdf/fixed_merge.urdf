<?xml version="1.0"?>
<!-- Fixed joints of every kind the importer merges, on a fixed-base arm:
     - `world` (no inertial) is welded to `base_link`: base_link's inertia becomes the root's;
     - `upper_arm` carries a welded `sensor` (with mass): a body without joints;
     - `forearm` is welded, through a rotated fixed joint, to `wrist_mount` (no inertial), and
       the wrist joint starts there: the mount is removed and the wrist origin is composed;
     - `flange` (no inertial) carries a welded `camera` (with mass): the composite is the flange;
     - `tool0` is a massless leaf on a fixed joint: dropped. -->
<robot name="fixed_merge">
  <link name="world"/>
  <joint name="world_to_base" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0.3"/>
  </joint>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="4.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.1" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="3"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.016" iyz="0" izz="0.016"/>
    </inertial>
  </link>
  <joint name="sensor_mount" type="fixed">
    <parent link="upper_arm"/>
    <child link="sensor"/>
    <origin xyz="0.1 0.04 0" rpy="0.3 0.2 0.1"/>
  </joint>
  <link name="sensor">
    <inertial>
      <origin xyz="0.01 0 0.005"/>
      <mass value="0.12"/>
      <inertia ixx="0.00004" ixy="0.000002" ixz="0" iyy="0.00003" iyz="0" izz="0.00005"/>
    </inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.12 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="forearm_to_mount" type="fixed">
    <parent link="forearm"/>
    <child link="wrist_mount"/>
    <origin xyz="0.25 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="wrist_mount"/>
  <joint name="wrist" type="revolute">
    <parent link="wrist_mount"/>
    <child link="flange"/>
    <origin xyz="0 0 0.02" rpy="0 0 0.5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <link name="flange"/>
  <joint name="flange_to_camera" type="fixed">
    <parent link="flange"/>
    <child link="camera"/>
    <origin xyz="0 0.03 0.04" rpy="0.1 0 0"/>
  </joint>
  <link name="camera">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0.2"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0004"/>
    </inertial>
  </link>
  <joint name="flange_to_tool" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.08"/>
  </joint>
  <link name="tool0"/>
</robot>
