<?xml version="1.0"?>
<!-- A CAD assembly, from its mate file or STEP assembly to a running task (docs/cad_import.md):
       roslaunch etasl_ros_control cad_assembly.launch mates:=$(rospack find etasl_ros_control)/config/cad/pegbar_calc.txt
       roslaunch etasl_ros_control cad_assembly.launch mates:=$(rospack find etasl_ros_control)/config/cad/hinge.step rviz:=true
     At launch time cad_to_task writes the task file (task_file, overwritten) and its DOF report and
     assumptions go to the parameter /cad_assembly/report. sim:=true runs the simulated peg cell
     (robot behind the RSI simulator, gripper, F/T sensor, scene + camera) with the generated task
     in robot mode and its SMACH sequence (node cad_sequence, result on /cad_sequence/result).
     The simulated peg cell knows only the peg bar's parts: any other assembly (scene:=free, the
     default when the mate file is not the peg bar) runs free-floating (node cad_preview): its
     parts are drawn as markers on /cad_preview/markers (rviz:=true, add a MarkerArray display):
     a STEP assembly's parts as their real shapes (OCC-tessellated STL meshes in mesh_dir), a mate
     file's as its box/cylinder primitives; the kinematic check of every mate is published on
     /cad_preview/result.
     With a robot named (robot:=kr6|ur5e, or urdf:=...; scene:=robot, the default then for an
     assembly other than the peg bar) the generated task runs in robot mode on that robot
     (integrator), its parts in front of it (node cad_robot_scene: camera stand-in, the parts move
     with the gripper, judged by the mates once placed; result with the scene on /cad_sequence/result):
       roslaunch etasl_ros_control cad_assembly.launch robot:=ur5e mates:=$(rospack find etasl_ros_control)/config/cad/box_corner.mates.yaml
     The peg cell is the KR6's only. -->
<launch>
  <arg name="mates" doc="mate file: ASM.mates.yaml, ASM_calc.txt, ASM_read.txt, or a STEP assembly ASM.step / ASM.stp (side file ASM.step.yaml next to it)"/>
  <arg name="mesh_dir" default="" doc="scene:=free: folder for the STEP parts' STL meshes ('' = a temporary folder)"/>
  <arg name="task_file" default="/tmp/cad_assembly_task.py" doc="generated task file (overwritten)"/>
  <arg name="sim" default="true" doc="simulate robot, gripper, sensor and camera"/>
  <arg name="robot" default="" doc="robot preset kr6 | ur5e for scene:=robot ('' = none: the peg cell's KR6, or free-floating parts)"/>
  <arg name="scene" default="$(eval 'peg_cell' if 'pegbar' in arg('mates') else ('robot' if arg('robot') else 'free'))"
       doc="peg_cell: the simulated peg cell with the KR6 (the peg bar); robot: the task in robot mode on robot/urdf, parts in front of it; free: free-floating parts drawn in rviz, kinematic check"/>
  <arg name="preset" value="$(eval arg('robot') or 'kr6')"/>
  <arg name="preset_urdf" value="$(eval find('etasl_ros_control') + '/urdf/' + {'kr6': 'kr6r900sixx.urdf', 'ur5e': 'ur5e.urdf'}[arg('preset')])"/>
  <arg name="urdf" default="$(arg preset_urdf)" doc="scene:=robot: robot URDF file"/>
  <arg name="tool_link" doc="URDF link that holds the part, handed to the generated task (presets: ee on the KR6's gripper, tool0 on the UR5e; another URDF: tool0)"
       default="$(eval {'kr6': 'ee', 'ur5e': 'tool0'}[arg('preset')] if arg('urdf') == arg('preset_urdf') else 'tool0')"/>
  <arg name="base_link" default="" doc="URDF link the chain starts at ('' = the URDF root)"/>
  <arg name="joints" default="" doc="joints to drive, 'a,b,c' ('' = the chain base_link..tool_link of the URDF)"/>
  <arg name="joint_limits" doc="scene:=robot: ros_control joint_limits YAML ('' = the URDF's limits)"
       default="$(eval (find('etasl_ros_control') + '/config/' + {'kr6': 'joint_limits.yaml', 'ur5e': 'ur5e_joint_limits.yaml'}[arg('preset')]) if arg('urdf') == arg('preset_urdf') else '')"/>
  <arg name="default_max_acceleration" default="10.0" doc="[rad/s^2] for joints without an acceleration limit"/>
  <arg name="q0" doc="scene:=robot: integrator start pose [rad], 'a,b,c' ('' = the integrator's default)"
       default="$(eval {'kr6': '0,-1.5707963267948966,1.5707963267948966,0,1.5707963267948966,0', 'ur5e': '0,-1.5707963267948966,1.5707963267948966,-1.5707963267948966,-1.5707963267948966,0'}[arg('preset')] if arg('urdf') == arg('preset_urdf') else '')"/>
  <arg name="origin" default="[0.45, 0.0, 0.05]" doc="scene:=robot: where the reference part stands [m, base frame]"/>
  <arg name="origin_yaw" default="auto" doc="scene:=robot: the reference part's yaw about z [rad], or auto: the first of 0, pi/2, -pi/2, pi with no part inserted towards the robot (more than 45 deg)"/>
  <arg name="camera_base_offset" default="[0.0, 0.0, 0.0]" doc="scene:=robot: [m] added to the camera's pose of the reference part (a calibration error: every part is then placed off by it, and the scene's judge must see it)"/>
  <arg name="seed_free" default="1" doc="scene:=free: seed of the parts' start poses"/>
  <arg name="hardware" default="integrator" doc="integrator (real-time paced; the reliable choice on a shared machine) or kuka_rsi (RSI simulator behind the driver)"/>
  <arg name="free_running" default="false" doc="hardware:=integrator only: free-running with /use_sim_time"/>
  <arg name="netft_max_age" default="$(eval 10.0 if arg('free_running') else 0.5)"
       doc="[s] ROS time after which the F/T input is stale (free-running sim time runs ahead of the wall clock)"/>
  <arg name="result_file" default="" doc="the sequence also writes its result JSON (with the scene state) here"/>
  <arg name="peg_set" default="h6"/>
  <arg name="seed" default="1"/>
  <arg name="noise" default="true"/>
  <arg name="n_scans" default="8"/>
  <arg name="rviz" default="false"/>
  <arg name="exit_on_done" default="false" doc="end the launch when the sequence is done"/>
  <arg name="stage_timeout" default="20.0" doc="[s] ROS time per step"/>
  <arg name="codegen" default="false" doc="compile the task to C (first start takes ~30 s)"/>
  <arg name="rsi_port" default="49152"/>
  <arg name="rsi_mode" default="velocity" doc="hardware:=kuka_rsi: velocity (VelCmd) or position (AK); the simulator plays the same"/>
  <arg name="gripper_port" default="5020"/>
  <arg name="netft_port" default="49153"/>
  <arg name="camera_prefix" default="/camera/parts"/>

  <!-- runs cad_to_task now: the task file exists before any node starts -->
  <param name="/cad_assembly/report" command="rosrun etasl_ros_control cad_to_task $(arg mates) -o $(arg task_file)"/>
  <arg name="use_sim_time" value="$(eval (arg('scene') == 'peg_cell' and arg('sim') and arg('hardware') == 'integrator' and arg('free_running')) or (arg('scene') == 'robot' and arg('free_running')))"/>
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <param name="robot_description" textfile="$(eval arg('urdf') if arg('scene') == 'robot' else find('etasl_ros_control') + '/urdf/peg_cell.urdf')"/>

  <group if="$(eval arg('scene') == 'peg_cell')">
  <rosparam subst_value="true">
joint_state_controller:
  type: joint_state_controller/JointStateController
  publish_rate: 250
etasl_controller_cmd:
  type: etasl_ros_control/EtaslController
  joints: [joint_a1, joint_a2, joint_a3, joint_a4, joint_a5, joint_a6]
  task_specification: $(arg task_file)
  input:
    names: [peg1_frame, peg2_frame, peg3_frame, peg4_frame, peg5_frame, block_frame, netft_data]
    types: [Frame, Frame, Frame, Frame, Frame, Frame, WrenchStamped]
  input_frames: {netft_data: ft_frame}
  input_max_age: {netft_data: $(arg netft_max_age)}
  output:
    names: [peg1_pose, peg2_pose, peg3_pose, peg4_pose, peg5_pose]
    types: [Frame, Frame, Frame, Frame, Frame]
  solver: {backend: daqp, reg: 1.0e-4, codegen: $(arg codegen)}
  fault_cycles: 25
  output_decimation: 5
  </rosparam>

  <node name="etasl_control_node" pkg="etasl_ros_control" type="etasl_control_node" output="screen" required="true">
    <param name="hardware" value="$(arg hardware)"/>
    <param name="realtime" value="$(eval not arg('use_sim_time'))"/>
    <param name="joint_limits_file" value="$(find etasl_ros_control)/config/joint_limits.yaml"/>
    <rosparam param="rsi" subst_value="true">{mode: $(arg rsi_mode), bind_host: 127.0.0.1, bind_port: $(arg rsi_port)}</rosparam>
  </node>
  <node if="$(eval arg('sim') and arg('hardware') == 'kuka_rsi')" name="kuka_rsi_simulator" pkg="etasl_ros_control"
        type="kuka_rsi_simulator" output="log">
    <param name="host" value="127.0.0.1"/>
    <param name="port" value="$(arg rsi_port)"/>
    <param name="mode" value="$(arg rsi_mode)"/>
  </node>
  <node name="jsc_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="joint_state_controller"/>
  <node name="etasl_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="--timeout 90 etasl_controller_cmd"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>

  <group if="$(arg sim)">
    <node name="robotiq_2f_simulator" pkg="etasl_ros_control" type="robotiq_2f_simulator" output="log"
          args="--port $(arg gripper_port)"/>
    <node name="netft_simulator" pkg="etasl_ros_control" type="netft_simulator" output="log"
          args="--port $(arg netft_port)"/>
    <node name="scene_simulator" pkg="etasl_ros_control" type="scene_simulator" output="log">
      <param name="peg_set" value="$(arg peg_set)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="noise" value="$(arg noise)"/>
      <param name="camera_prefix" value="$(arg camera_prefix)"/>
    </node>
    <node name="sim_bridge" pkg="etasl_ros_control" type="sim_bridge" output="log"/>
  </group>
  <node name="robotiq_2f_driver" pkg="etasl_ros_control" type="robotiq_2f_driver" output="log">
    <param name="transport" value="tcp"/>
    <param name="address" value="127.0.0.1"/>
    <param name="port" value="$(arg gripper_port)"/>
    <param name="timeout" value="1.0"/>   <!-- [s] Modbus response timeout: room for a loaded (free-running) machine -->
  </node>
  <node name="netft_driver" pkg="etasl_ros_control" type="netft_driver" output="log">
    <param name="address" value="127.0.0.1"/>
    <param name="port" value="$(arg netft_port)"/>
    <param name="frame_id" value="ft_frame"/>
    <!-- [s] wall: the RDT simulator is a Python process on a possibly loaded host (smach_peg.launch gives its simulated devices 2 s too) -->
    <param name="max_age" value="$(eval 2.0 if arg('sim') else 0.2)"/>
    <remap from="netft_data" to="/etasl_controller_cmd/netft_data"/>
  </node>
  <node name="pose_republisher" pkg="etasl_ros_control" type="pose_republisher" output="log">
    <param name="controller" value="etasl_controller_cmd"/>
    <param name="camera_prefix" value="/camera/averaged"/>
    <param name="rate_hz" value="0"/>
  </node>

  <node name="cad_sequence" pkg="etasl_ros_control" type="cad_to_task" args="sequence" output="screen"
        required="$(arg exit_on_done)">
    <param name="task_file" value="$(arg task_file)"/>
    <param name="n_scans" value="$(arg n_scans)"/>
    <param name="camera_prefix" value="$(arg camera_prefix)"/>
    <param name="averaged_prefix" value="/camera/averaged"/>
    <param name="scan_service" value="/scene_simulator/scan"/>
    <param name="stage_timeout" value="$(arg stage_timeout)"/>
    <param name="start_delay" value="1.0"/>
    <param name="exit_on_done" value="$(arg exit_on_done)"/>
    <param name="result_file" value="$(arg result_file)"/>
  </node>
  </group>

  <!-- any robot: the task in robot mode, the parts in front of the robot (cad_robot_scene), gripper simulator + driver -->
  <group if="$(eval arg('scene') == 'robot')">
  <rosparam subst_value="true">
joint_state_controller:
  type: joint_state_controller/JointStateController
  publish_rate: 250
etasl_controller_cmd:
  type: etasl_ros_control/EtaslController
  task_specification: $(arg task_file)
  input: all                  # the generated task's part frames (and netft_data: no F/T sensor here, it stays 0)
  output: all
  solver: {backend: daqp, reg: 1.0e-4, codegen: $(arg codegen)}
  fault_cycles: 25
  output_decimation: 5
  </rosparam>
  <param name="etasl_controller_cmd/tool_link" value="$(arg tool_link)"/>
  <param name="etasl_controller_cmd/base_link" value="$(arg base_link)"/>
  <node name="etasl_control_node" pkg="etasl_ros_control" type="etasl_control_node" output="screen" required="true">
    <param name="hardware" value="integrator"/>
    <param name="realtime" value="$(eval not arg('use_sim_time'))"/>
    <param name="joint_limits_file" value="$(eval arg('joint_limits') or 'urdf')"/>
    <param name="default_max_acceleration" value="$(arg default_max_acceleration)" type="double"/>
    <param name="joints" value="$(arg joints)" type="str"/>
    <param name="tool_link" value="$(arg tool_link)"/>
    <param name="base_link" value="$(arg base_link)"/>
    <param name="initial_position" value="$(arg q0)" type="str"/>
  </node>
  <node name="jsc_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="joint_state_controller"/>
  <node name="etasl_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="--timeout 90 etasl_controller_cmd"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher"/>
  <node name="robotiq_2f_simulator" pkg="etasl_ros_control" type="robotiq_2f_simulator" output="log"
        args="--port $(arg gripper_port)"/>
  <node name="robotiq_2f_driver" pkg="etasl_ros_control" type="robotiq_2f_driver" output="log">
    <param name="transport" value="tcp"/>
    <param name="address" value="127.0.0.1"/>
    <param name="port" value="$(arg gripper_port)"/>
    <param name="timeout" value="1.0"/>
  </node>
  <node name="cad_robot_scene" pkg="etasl_ros_control" type="cad_to_task" args="robot_scene" output="log">
    <param name="mates" value="$(arg mates)"/>
    <rosparam param="origin" subst_value="true">$(arg origin)</rosparam>
    <rosparam param="camera_base_offset" subst_value="true">$(arg camera_base_offset)</rosparam>
    <param name="origin_yaw" value="$(arg origin_yaw)" type="str"/>
    <param name="seed" value="$(arg seed_free)"/>
    <param name="tool_link" value="$(arg tool_link)"/>
    <param name="base_link" value="$(arg base_link)"/>
    <param name="camera_prefix" value="$(arg camera_prefix)"/>
  </node>
  <node name="cad_sequence" pkg="etasl_ros_control" type="cad_to_task" args="sequence" output="screen"
        required="$(arg exit_on_done)">
    <param name="task_file" value="$(arg task_file)"/>
    <param name="parts" value="auto"/>
    <param name="n_scans" value="2"/>   <!-- the scene's poses are exact -->
    <param name="camera_prefix" value="$(arg camera_prefix)"/>
    <param name="averaged_prefix" value="/camera/averaged"/>
    <param name="scan_service" value="/cad_robot_scene/scan"/>
    <param name="scene_state_topic" value="/cad_robot_scene/state"/>
    <param name="stage_timeout" value="$(arg stage_timeout)"/>
    <param name="start_delay" value="1.0"/>
    <param name="exit_on_done" value="$(arg exit_on_done)"/>
    <param name="result_file" value="$(arg result_file)"/>
  </node>
  </group>

  <!-- any other assembly: free-floating parts, drawn (cad_preview/markers), kinematic check on cad_preview/result -->
  <node if="$(eval arg('scene') == 'free')" name="cad_preview" pkg="etasl_ros_control" type="cad_to_task"
        args="preview" output="screen" required="$(arg exit_on_done)">
    <param name="mates" value="$(arg mates)"/>
    <param name="task_file" value="$(eval arg('task_file').replace('.py', '_free.py'))"/>
    <param name="seed" value="$(arg seed_free)"/>
    <param name="mesh_dir" value="$(arg mesh_dir)"/>
    <param name="exit_on_done" value="$(arg exit_on_done)"/>
    <param name="result_file" value="$(arg result_file)"/>
  </node>
  <node if="$(eval arg('scene') == 'free' and arg('rviz'))" name="preview_tf" pkg="etasl_ros_control"
        type="static_tf" args="0 0 0 0 0 0 world base_link"/>
  <node if="$(eval arg('rviz') and arg('scene') == 'peg_cell')" name="rviz" pkg="rviz" type="rviz"
        args="-d $(find etasl_ros_control)/config/peg.rviz"/>
  <node if="$(eval arg('rviz') and arg('scene') == 'free')" name="rviz" pkg="rviz" type="rviz"
        args="-d $(find etasl_ros_control)/config/cad/cad_preview.rviz"/>
</launch>
