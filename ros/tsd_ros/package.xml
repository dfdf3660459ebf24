<?xml version="1.0"?>
<!-- A ROS 1 package of launch files and node wrappers for tsd's nodes (tsd.ros.push, tsd.ros.sim).
     No build step: put this folder on ROS_PACKAGE_PATH and install the tsd wheel. -->
<package format="2">
  <name>tsd_ros</name>
  <version>0.1.0</version>
  <description>Push a box to a goal with a tsd policy: the push node, a simulated robot, launch files, an RViz config.</description>
  <maintainer email="tsd@example.org">tsd developers</maintainer>
  <license>MIT</license>
  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
</package>
