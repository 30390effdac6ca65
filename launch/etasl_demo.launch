<?xml version="1.0"?>
<!-- Demo: the control node with the velocity-integrating simulated KR6, a JointStateController,
     the eTaSL controller running config/tasks/demo_frame_target.py, and robot_state_publisher.
       roslaunch etasl_ros_control etasl_demo.launch
       rosservice call /etasl_controller_cmd/activate_cmd "command: '+global.circle'"
     sim:=true runs the integrator free-running with /use_sim_time (the node publishes /clock). -->
<launch>
  <arg name="sim" default="false" doc="free-running integrator with sim time"/>
  <arg name="hardware" default="integrator" doc="integrator or kuka_rsi"/>
  <arg name="urdf" default="$(find etasl_ros_control)/urdf/kr6r900sixx.urdf"/>
  <arg name="start_etasl" default="true"/>

  <param name="/use_sim_time" value="$(arg sim)"/>
  <param name="robot_description" textfile="$(arg urdf)"/>
  <rosparam command="load" file="$(find etasl_ros_control)/config/etasl_demo.yaml" subst_value="true"/>

  <node name="etasl_control_node" pkg="etasl_ros_control" type="etasl_control_node" output="screen" required="true">
    <param name="hardware" value="$(arg hardware)"/>
    <param name="realtime" value="$(eval not arg('sim'))"/>
    <param name="joint_limits_file" value="$(find etasl_ros_control)/config/joint_limits.yaml"/>
  </node>

  <node name="jsc_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="joint_state_controller"/>
  <node name="etasl_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="etasl_controller_cmd"
        if="$(arg start_etasl)"/>

  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
</launch>
