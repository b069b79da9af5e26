<?xml version="1.0"?>
<!-- BlueROV2-like vehicle (6 T200, five axes), from config/bluerov2.yaml.
     Each thruster is a continuous joint of base_link: its origin is the thruster position and its
     axis the direction of positive thrust (frame base_link: FLU, x forward, y left, z up).
     The base link's inertial origin is the centre of mass of the config.
     Expand with: xacro bluerov2.urdf.xacro -->
<robot name="bluerov2" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <xacro:macro name="thruster" params="name xyz axis">
    <link name="${name}_link">
      <inertial>
        <mass value="0.34"/>
        <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>
      </inertial>
    </link>
    <joint name="${name}" type="continuous">
      <parent link="base_link"/>
      <child link="${name}_link"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
    </joint>
  </xacro:macro>

  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0"/>
      <mass value="11.5"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
  </link>

  <xacro:thruster name="front_port" xyz="0.156 0.111 -0.085" axis="0.7071067811865476 -0.7071067811865476 0.0"/>
  <xacro:thruster name="front_stbd" xyz="0.156 -0.111 -0.085" axis="0.7071067811865476 0.7071067811865476 0.0"/>
  <xacro:thruster name="rear_port" xyz="-0.156 0.111 -0.085" axis="0.7071067811865476 0.7071067811865476 0.0"/>
  <xacro:thruster name="rear_stbd" xyz="-0.156 -0.111 -0.085" axis="0.7071067811865476 -0.7071067811865476 0.0"/>
  <xacro:thruster name="vertical_port" xyz="0.0 0.111 0.0" axis="0.0 0.0 1.0"/>
  <xacro:thruster name="vertical_stbd" xyz="0.0 -0.111 0.0" axis="0.0 0.0 1.0"/>

</robot>
