<?xml version="1.0"?>
<!-- A cart-pole: a cart sliding along a rail (prismatic, x) carrying a pole that swings about
     the cart's y axis (continuous). The rail is tilted by a fixed rpy on the slider's origin.
     Fixed base. -->
<robot name="cart_pole">
  <material name="blue"><color rgba="0 0 1 1"/></material>
  <link name="rail">
    <inertial>
      <mass value="5.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="2.0" iyz="0" izz="2.0"/>
    </inertial>
    <visual><geometry><box size="3 0.05 0.05"/></geometry><material name="blue"/></visual>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <origin xyz="0 0 0.1" rpy="0 0.1 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="100" velocity="5"/>
  </joint>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="1.2"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.009"/>
    </inertial>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0.03 0 0.05"/>
    <axis xyz="0 1 0"/>
    <limit effort="0" velocity="0"/>
  </joint>
  <link name="pole">
    <inertial>
      <origin xyz="0 0 0.3" rpy="0.2 0 0.4"/>
      <mass value="0.25"/>
      <inertia ixx="0.0075" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.00005"/>
    </inertial>
  </link>
</robot>
