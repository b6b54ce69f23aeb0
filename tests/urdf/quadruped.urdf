<?xml version="1.0"?>
<!-- A quadruped-like floating tree: a trunk and 4 legs of 3 joints (hip abduction, hip flexion,
     knee) = 12 joints. Joint origins carry rpy rotations, the axes are not aligned with the
     frames, and the inertials are rotated and offset. Visual, collision, transmission and gazebo
     elements are there to be ignored. Import with base floating. -->
<robot name="quadruped">
  <link name="trunk">
    <inertial>
      <origin xyz="0.012 -0.003 0.021" rpy="0.05 -0.02 0.1"/>
      <mass value="9.3"/>
      <inertia ixx="0.082" ixy="0.0011" ixz="-0.0023" iyy="0.24" iyz="0.0005" izz="0.27"/>
    </inertial>
    <visual><geometry><box size="0.5 0.25 0.12"/></geometry></visual>
    <collision><geometry><mesh filename="package://quadruped/meshes/trunk.dae" scale="1 1 1"/></geometry></collision>
  </link>
  <joint name="FL_hip_abduction" type="revolute">
    <parent link="trunk"/>
    <child link="FL_hip"/>
    <origin xyz="0.24 0.07 -0.01" rpy="0.08 0.05 0.03"/>
    <axis xyz="1 0.08 0.03"/>
    <limit lower="-0.8" upper="0.8" effort="33.5" velocity="21"/>
  </joint>
  <link name="FL_hip">
    <inertial>
      <origin xyz="-0.004 0.011 0.0005" rpy="0 0.2 0.1"/>
      <mass value="0.69"/>
      <inertia ixx="0.00047" ixy="-9.4e-06" ixz="0.0000034" iyy="0.00081" iyz="5e-07" izz="0.00055"/>
    </inertial>
    <visual><geometry><mesh filename="package://quadruped/meshes/hip.dae"/></geometry></visual>
  </link>
  <joint name="FL_hip_flexion" type="revolute">
    <parent link="FL_hip"/>
    <child link="FL_thigh"/>
    <origin xyz="0 0.083 0" rpy="0 0.15 0"/>
    <axis xyz="0.05 1 -0.04"/>
    <limit lower="-1.6" upper="3.5" effort="33.5" velocity="21"/>
  </joint>
  <link name="FL_thigh">
    <inertial>
      <origin xyz="-0.0032 -0.0219 -0.0271" rpy="0.03 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.0056" ixy="-3.9e-06" ixz="0.00037" iyy="0.0058" iyz="4.4e-05" izz="0.0010"/>
    </inertial>
  </link>
  <joint name="FL_knee" type="revolute">
    <parent link="FL_thigh"/>
    <child link="FL_calf"/>
    <origin xyz="0 0 -0.2" rpy="0.02 -0.4 0.01"/>
    <axis xyz="0 0.97 0.1"/>
    <limit lower="-2.7" upper="-0.9" effort="44.4" velocity="15.7"/>
  </joint>
  <link name="FL_calf">
    <inertial>
      <origin xyz="0.006 0 -0.11" rpy="0 0.05 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0021" ixy="0" ixz="-0.000017" iyy="0.0021" iyz="0" izz="0.000039"/>
    </inertial>
  </link>
  <transmission name="FL_knee_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="FL_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
  <joint name="FR_hip_abduction" type="revolute">
    <parent link="trunk"/>
    <child link="FR_hip"/>
    <origin xyz="0.24 -0.07 -0.01" rpy="-0.08 0.05 -0.03"/>
    <axis xyz="1 -0.08 0.03"/>
    <limit lower="-0.8" upper="0.8" effort="33.5" velocity="21"/>
  </joint>
  <link name="FR_hip">
    <inertial>
      <origin xyz="-0.004 -0.011 0.0005" rpy="0 0.2 -0.1"/>
      <mass value="0.69"/>
      <inertia ixx="0.00047" ixy="9.4e-06" ixz="0.0000034" iyy="0.00081" iyz="-5e-07" izz="0.00055"/>
    </inertial>
    <visual><geometry><mesh filename="package://quadruped/meshes/hip.dae"/></geometry></visual>
  </link>
  <joint name="FR_hip_flexion" type="revolute">
    <parent link="FR_hip"/>
    <child link="FR_thigh"/>
    <origin xyz="0 -0.083 0" rpy="0 0.15 0"/>
    <axis xyz="0.05 1 -0.04"/>
    <limit lower="-1.6" upper="3.5" effort="33.5" velocity="21"/>
  </joint>
  <link name="FR_thigh">
    <inertial>
      <origin xyz="-0.0032 0.0219 -0.0271" rpy="0.03 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.0056" ixy="3.9e-06" ixz="0.00037" iyy="0.0058" iyz="-4.4e-05" izz="0.0010"/>
    </inertial>
  </link>
  <joint name="FR_knee" type="revolute">
    <parent link="FR_thigh"/>
    <child link="FR_calf"/>
    <origin xyz="0 0 -0.2" rpy="-0.02 -0.4 0.01"/>
    <axis xyz="0 0.97 0.1"/>
    <limit lower="-2.7" upper="-0.9" effort="44.4" velocity="15.7"/>
  </joint>
  <link name="FR_calf">
    <inertial>
      <origin xyz="0.006 0 -0.11" rpy="0 0.05 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0021" ixy="0" ixz="-0.000017" iyy="0.0021" iyz="0" izz="0.000039"/>
    </inertial>
  </link>
  <transmission name="FR_knee_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="FR_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
  <joint name="HL_hip_abduction" type="revolute">
    <parent link="trunk"/>
    <child link="HL_hip"/>
    <origin xyz="-0.24 0.07 -0.01" rpy="0.08 -0.05 -0.03"/>
    <axis xyz="1 0.08 0.03"/>
    <limit lower="-0.8" upper="0.8" effort="33.5" velocity="21"/>
  </joint>
  <link name="HL_hip">
    <inertial>
      <origin xyz="0.004 0.011 0.0005" rpy="0 0.2 0.1"/>
      <mass value="0.69"/>
      <inertia ixx="0.00047" ixy="-9.4e-06" ixz="0.0000034" iyy="0.00081" iyz="5e-07" izz="0.00055"/>
    </inertial>
    <visual><geometry><mesh filename="package://quadruped/meshes/hip.dae"/></geometry></visual>
  </link>
  <joint name="HL_hip_flexion" type="revolute">
    <parent link="HL_hip"/>
    <child link="HL_thigh"/>
    <origin xyz="0 0.083 0" rpy="0 0.15 0"/>
    <axis xyz="0.05 1 -0.04"/>
    <limit lower="-1.6" upper="3.5" effort="33.5" velocity="21"/>
  </joint>
  <link name="HL_thigh">
    <inertial>
      <origin xyz="-0.0032 -0.0219 -0.0271" rpy="0.03 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.0056" ixy="-3.9e-06" ixz="0.00037" iyy="0.0058" iyz="4.4e-05" izz="0.0010"/>
    </inertial>
  </link>
  <joint name="HL_knee" type="revolute">
    <parent link="HL_thigh"/>
    <child link="HL_calf"/>
    <origin xyz="0 0 -0.2" rpy="0.02 -0.4 0.01"/>
    <axis xyz="0 0.97 0.1"/>
    <limit lower="-2.7" upper="-0.9" effort="44.4" velocity="15.7"/>
  </joint>
  <link name="HL_calf">
    <inertial>
      <origin xyz="0.006 0 -0.11" rpy="0 0.05 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0021" ixy="0" ixz="-0.000017" iyy="0.0021" iyz="0" izz="0.000039"/>
    </inertial>
  </link>
  <transmission name="HL_knee_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="HL_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
  <joint name="HR_hip_abduction" type="revolute">
    <parent link="trunk"/>
    <child link="HR_hip"/>
    <origin xyz="-0.24 -0.07 -0.01" rpy="-0.08 -0.05 0.03"/>
    <axis xyz="1 -0.08 0.03"/>
    <limit lower="-0.8" upper="0.8" effort="33.5" velocity="21"/>
  </joint>
  <link name="HR_hip">
    <inertial>
      <origin xyz="0.004 -0.011 0.0005" rpy="0 0.2 -0.1"/>
      <mass value="0.69"/>
      <inertia ixx="0.00047" ixy="9.4e-06" ixz="0.0000034" iyy="0.00081" iyz="-5e-07" izz="0.00055"/>
    </inertial>
    <visual><geometry><mesh filename="package://quadruped/meshes/hip.dae"/></geometry></visual>
  </link>
  <joint name="HR_hip_flexion" type="revolute">
    <parent link="HR_hip"/>
    <child link="HR_thigh"/>
    <origin xyz="0 -0.083 0" rpy="0 0.15 0"/>
    <axis xyz="0.05 1 -0.04"/>
    <limit lower="-1.6" upper="3.5" effort="33.5" velocity="21"/>
  </joint>
  <link name="HR_thigh">
    <inertial>
      <origin xyz="-0.0032 0.0219 -0.0271" rpy="0.03 0 0"/>
      <mass value="1.01"/>
      <inertia ixx="0.0056" ixy="3.9e-06" ixz="0.00037" iyy="0.0058" iyz="-4.4e-05" izz="0.0010"/>
    </inertial>
  </link>
  <joint name="HR_knee" type="revolute">
    <parent link="HR_thigh"/>
    <child link="HR_calf"/>
    <origin xyz="0 0 -0.2" rpy="-0.02 -0.4 0.01"/>
    <axis xyz="0 0.97 0.1"/>
    <limit lower="-2.7" upper="-0.9" effort="44.4" velocity="15.7"/>
  </joint>
  <link name="HR_calf">
    <inertial>
      <origin xyz="0.006 0 -0.11" rpy="0 0.05 0"/>
      <mass value="0.17"/>
      <inertia ixx="0.0021" ixy="0" ixz="-0.000017" iyy="0.0021" iyz="0" izz="0.000039"/>
    </inertial>
  </link>
  <transmission name="HR_knee_tran">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="HR_knee"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
  <gazebo><plugin name="control" filename="libgazebo_ros_control.so"/></gazebo>
</robot>
