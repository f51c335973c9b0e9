<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>oswec_ros</name>
  <version>0.1.0</version>
  <description>Digital twin of an oscillating surge wave energy converter: sea-state, flap-dynamics, PTO controller, recorder and Rerun bridge nodes.</description>
  <maintainer email="dev@oswec-ros.local">oswec_ros developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>oswec_interfaces</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
