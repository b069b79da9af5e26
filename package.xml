<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sauvim_thrusters</name>
  <version>0.1.0</version>
  <description>
    Thrust allocation, thruster amplifier simulation and wrench estimation from shaft speeds
    for underwater vehicles with redundant thrusters, after Hanai, Rosa and Choi (SAUVIM).
  </description>
  <maintainer email="sauvim-thrusters@example.com">sauvim_thrusters developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- geometry from the robot description (geometry.source robot_description, thruster_geometry) -->
  <exec_depend>xacro</exec_depend>
  <exec_depend>urdfdom_py</exec_depend>
  <!-- ardusub_bridge's MAVLink; where rosdep lacks the key: pip install pymavlink==2.4.50 -->
  <exec_depend>python3-pymavlink</exec_depend>
  <!-- robot_state_publisher is optional: the description launch file uses it where installed,
       else the package's robot_description_publisher -->
  <!-- daqp (the allocator's QP solver) has no apt package: pip install daqp==0.11.0 -->
  <!-- rosbags (only for the demo's bag option) has no apt package or rosdep key:
       pip install rosbags==0.11.9 -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
