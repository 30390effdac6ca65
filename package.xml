<?xml version="1.0"?>
<package format="3">
  <name>etasl_ros_control</name>
  <version>0.1.0</version>
  <description>
    CAD assembly mates to constraint-based robot control: an eTaSL-style task
    specification and QP solver in Python, the geometric3 mate library, a
    ros_control-shaped control layer with a KUKA RSI hardware interface, and
    the KUKA KR6 R900 peg-in-hole application.
  </description>
  <maintainer email="dev@etasl-ros-control.invalid">etasl_ros_control developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>std_srvs</depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rospy</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <test_depend>rostest</test_depend>
</package>
