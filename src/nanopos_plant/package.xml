<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nanopos_plant</name>
  <version>0.1.0</version>
  <description>The emulated stage: modal model, DAQ chain and its discretisation, payload events, references, stage identification.</description>
  <maintainer email="nanopos@example.invalid">nanopos developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>nanopos_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
