<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nanopos_controller</name>
  <version>0.1.0</version>
  <description>Control-law kernels, tuning rules, stability checks, the controller and supervisor nodes.</description>
  <maintainer email="nanopos@example.invalid">nanopos developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>nanopos_interfaces</exec_depend>
  <exec_depend>nanopos_common</exec_depend>
  <exec_depend>nanopos_plant</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
