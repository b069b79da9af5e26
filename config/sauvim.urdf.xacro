<?xml version="1.0"?>
<!-- SAUVIM (8 thrusters, all six axes), from config/sauvim.yaml.
     Each thruster is a continuous joint of base_link: its origin is the thruster position and its
     axis the direction of positive thrust (frame base_link: FLU, x forward, y left, z up).
     The base link's inertial origin is the centre of mass of the config.
     Expand with: xacro sauvim.urdf.xacro -->
<robot name="sauvim" xmlns:xacro="http://www.ros.org/wiki/xacro">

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
      <origin xyz="0.05 0.0 0.1"/>
      <mass value="200.0"/>
      <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial>
  </link>

  <xacro:thruster name="surge_port" xyz="-2.55 0.7 -0.4" axis="1.0 0.0 0.0"/>
  <xacro:thruster name="surge_stbd" xyz="-2.55 -0.7 -0.4" axis="1.0 0.0 0.0"/>
  <xacro:thruster name="sway_bow" xyz="2.05 0.0 -0.35" axis="0.0 1.0 0.0"/>
  <xacro:thruster name="sway_stern" xyz="-1.85 0.0 -0.35" axis="0.0 1.0 0.0"/>
  <xacro:thruster name="heave_bow_port" xyz="1.75 0.65 0.05" axis="0.0 0.0 1.0"/>
  <xacro:thruster name="heave_bow_stbd" xyz="1.75 -0.65 0.05" axis="0.0 0.0 1.0"/>
  <xacro:thruster name="heave_stern_port" xyz="-1.6 0.65 0.05" axis="0.0 0.0 1.0"/>
  <xacro:thruster name="heave_stern_stbd" xyz="-1.6 -0.65 0.05" axis="0.0 0.0 1.0"/>

</robot>
