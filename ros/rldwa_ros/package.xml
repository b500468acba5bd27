<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rldwa_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 wrapper of the rldwa person follower (RL-DWA): /scan, /odom, /person, TF in, /cmd_vel out.</description>
  <maintainer email="rldwa@example.invalid">rldwa developers</maintainer>
  <license>MIT</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- the rldwa Python package itself: pip install rldwa (or -e the repository) in the same
       environment; it is not a rosdep key -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
