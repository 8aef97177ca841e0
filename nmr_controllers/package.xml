<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nmr_controllers</name>
  <version>0.1.0</version>
  <description>Swappable outer-loop pose controllers (geometric tracker, Kanayama, SMC, HGO-SMC) for a velocity-controlled differential-drive robot.</description>
  <maintainer email="dev@nmr.invalid">nmr developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>nmr_msgs_util</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
