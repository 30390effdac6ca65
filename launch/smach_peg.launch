<?xml version="1.0"?>
<!-- The peg-in-hole application (thesis chapters 6-7): 5 pegs into the bar.
       roslaunch etasl_ros_control smach_peg.launch                 # everything simulated
       roslaunch etasl_ros_control smach_peg.launch sim:=false      # real robot over RSI, devices simulated
       roslaunch etasl_ros_control smach_peg.launch sim:=false connected:=true   # every device real
       roslaunch etasl_ros_control smach_peg.launch sim:=false connected:=true scan_source:=fixed
     sim:=false connected:=true starts no simulator of any kind: robot, gripper, F/T sensor and
     camera are the devices at their addresses; part poses come from scan_source: camera (a camera
     pipeline streaming PoseStamped on camera_prefix/<part>) or fixed (config/peg_layout.yaml).
     sim:=true runs robot (RSI simulator behind the real kuka_rsi driver, or hardware:=integrator),
     gripper, F/T sensor and camera simulated; the run report goes to report_dir/<time>/. -->
<launch>
  <arg name="sim" default="true" doc="simulate robot, gripper, sensor and camera"/>
  <arg name="connected" default="false" doc="with sim:=false: true = real gripper/sensor/camera too"/>
  <arg name="hardware" default="kuka_rsi" doc="kuka_rsi (with sim: the RSI simulator behind the driver) or integrator"/>
  <arg name="rsi_mode" default="velocity"
       doc="hardware:=kuka_rsi: velocity (VelCmd, RSI_ON #RELATIVE, the thesis's KRL program) or position (AK, #ABSOLUTE, kuka_experimental's); must match the robot's"/>
  <arg name="free_running" default="false" doc="hardware:=integrator only: free-running with /use_sim_time"/>
  <arg name="speed" default="1.0" doc="task speed input (scales the gains)"/>
  <arg name="task_language" default="py" doc="py: config/tasks/peg_in_hole.py, lua: its eTaSL Lua twin peg_in_hole.lua"/>
  <arg name="peg_set" default="h6" doc="loose | d9 | h6"/>
  <arg name="seed" default="1"/>
  <arg name="scene_max_input_age" default="2.0" doc="[s] the scene simulator stops itself (error) when its /joint_states are older (fault tests: a tiny value); over the host's RSI silence timeout (1.0 s), so a silent robot is named by the host, not by the world"/>
  <arg name="physics" default="rules" doc="who judges contact in the simulated scene: rules (peg_geometry's contact rule) or mujoco (the MuJoCo engine)"/>
  <arg name="noise" default="true" doc="camera noise (sigma 0.2 mm, 0.05 deg)"/>
  <arg name="grasp_residual" default="$(arg noise)" doc="gripper centring residual (0.05 mm, 0.05 deg per axis); follows noise"/>
  <arg name="n_scans" default="8" doc="camera scans averaged per request"/>
  <arg name="n_pegs" default="5"/>
  <arg name="plot" default="false" doc="live plot of joint velocities vs limits, forces, active groups (window, or headless report_dir/live_plot.png)"/>
  <arg name="plot_tool" default="live_plot" doc="live_plot (matplotlib) or rqt_plot (when installed: the joint velocities, as the original)"/>
  <arg name="rviz" default="false"/>
  <arg name="record" default="false" doc="rosbag of the run into report_dir (made if missing; report.json names it)"/>
  <arg name="report_dir" default="$(find etasl_ros_control)/results"/>
  <arg name="latest" default="" doc="also copy the report to report_dir/latest (make sim: sim-latest)"/>
  <arg name="exit_on_done" default="false" doc="end the launch when the report is written"/>
  <arg name="stage_timeout" default="20.0" doc="[s] ROS time per motion stage"/>
  <arg name="rt_priority" default="30" doc="SCHED_FIFO priority of the control loop (0: none; taken where the process may, e.g. root; else a WARN and none)"/>
  <!-- fault injection (README "Fault injection"; nodes/fault_injector.py) -->
  <arg name="fault" default="" doc="'' | gripper_down | netft_silent | netft_error | stop | camera_nan | camera_jump | missing_peg | rsi_burst | scene_stall | scene_error"/>
  <arg name="fault_at" default="" doc="peg_sequence state at which the fault fires (e.g. INSERT_1); '' = at the start"/>
  <arg name="fault_part" default="peg_1" doc="camera_nan / camera_jump: the part whose poses break"/>
  <arg name="fault_scans" default="0" doc="camera_nan / camera_jump: scans broken (0 = every scan)"/>
  <arg name="fault_duration" default="0.0" doc="[s] wall: gripper_down / netft_silent / netft_error / camera faults end after this (0 = lasting)"/>
  <arg name="missing_pegs" default="[]" doc="pegs not in the rack, e.g. [2] (sim only)"/>
  <arg name="rsi_burst_length" default="0" doc="RSI simulator: datagrams lost per burst (0 = none)"/>
  <arg name="rsi_burst_period" default="0" doc="RSI simulator: cycles (4 ms) between burst starts"/>
  <arg name="rsi_sim_mode" default="$(arg rsi_mode)" doc="RSI simulator: the robot's mode (fault rsi_wrong_mode: the other one)"/>
  <arg name="rsi_sim_ipoc_step" default="4" doc="RSI simulator: IPOC advance per cycle (4: KR C4; 1: kuka_experimental's simulator)"/>

  <!-- device addresses -->
  <arg name="rsi_port" default="49152" doc="host RSI UDP port"/>
  <arg name="rsi_io_process" default="true" doc="RSI socket I/O in a child process (answers in time on a loaded host)"/>
  <arg name="rsi_bind" default="$(eval '127.0.0.1' if arg('sim') else '0.0.0.0')"/>
  <arg name="rsi_robot_host" default="$(eval '127.0.0.1' if arg('sim') else '192.168.1.20')"
       doc="RSI address of the KR C4 (docs/kuka_rsi.md): only its datagrams are accepted ('' = any sender)"/>
  <arg name="rsi_auto_reconnect" default="$(arg sim)"
       doc="after a lost robot (no datagram for 1 s) take its next RSI session by itself (else ~restart_hardware)"/>
  <arg name="hardware_timeout" default="30.0" doc="[s] wall: the sequence waits this long for the robot's first datagram"/>
  <arg name="rsi_cpu" default="$(eval 'last' if arg('sim') else '-1')"
       doc="CPU of the RSI I/O process (and, with sim, of the RSI simulator): index, last or -1 (none)"/>
  <arg name="gripper_transport" default="tcp" doc="tcp (Modbus TCP) or rtu (serial)"/>
  <arg name="gripper_address" default="$(eval '127.0.0.1' if arg('sim') or not arg('connected') else '192.168.1.11')"/>
  <arg name="gripper_port" default="$(eval 5020 if arg('sim') or not arg('connected') else 502)"/>
  <arg name="gripper_device" default="/dev/ttyUSB0"/>
  <arg name="netft_address" default="$(eval '127.0.0.1' if arg('sim') or not arg('connected') else '192.168.1.1')"/>
  <arg name="netft_port" default="$(eval 49153 if arg('sim') or not arg('connected') else 49152)"/>
  <arg name="camera_prefix" default="/camera/parts"/>
  <arg name="scan_source" default="$(eval 'service' if arg('sim') or not arg('connected') else 'camera')"
       doc="part poses: service (the simulated camera's scan service), camera (a window of the camera pipeline's PoseStamped stream), fixed (config/peg_layout.yaml, thesis 6.8)"/>
  <arg name="scan_timeout" default="3.0" doc="[s] wall: the camera may take this long per scan (camera: n_scans poses per part)"/>

  <!-- every argument value checked now, while roslaunch parses (a node dying later leaves roslaunch at exit 0);
       one stack per master; record:=true (rosbag) and plot:=true (live_plot.png) make report_dir -->
  <arg name="_mkdir" value="$(eval ('--mkdir ' + arg('report_dir')) if arg('record') or arg('plot') else '')"/>
  <param name="/etasl_launch/smach_peg" command="$(find etasl_ros_control)/scripts/launch_check smach_peg.launch
      --single-stack /etasl_control_node $(arg _mkdir) peg_set='$(arg peg_set)' hardware='$(arg hardware)'
      rsi_mode='$(arg rsi_mode)' rsi_sim_mode='$(arg rsi_sim_mode)' rsi_sim_ipoc_step='$(arg rsi_sim_ipoc_step)'
      task_language='$(arg task_language)' plot_tool='$(arg plot_tool)' scan_source='$(arg scan_source)'
      gripper_transport='$(arg gripper_transport)' fault='$(arg fault)' sim='$(arg sim)' connected='$(arg connected)'
      free_running='$(arg free_running)' noise='$(arg noise)' plot='$(arg plot)' rviz='$(arg rviz)'
      record='$(arg record)' exit_on_done='$(arg exit_on_done)' rsi_auto_reconnect='$(arg rsi_auto_reconnect)'
      rsi_io_process='$(arg rsi_io_process)' n_pegs='$(arg n_pegs)' n_scans='$(arg n_scans)' seed='$(arg seed)'
      speed='$(arg speed)' stage_timeout='$(arg stage_timeout)' hardware_timeout='$(arg hardware_timeout)'
      scan_timeout='$(arg scan_timeout)' rt_priority='$(arg rt_priority)' rsi_port='$(arg rsi_port)'
      gripper_port='$(arg gripper_port)' netft_port='$(arg netft_port)' physics='$(arg physics)'"/>
  <arg name="task_file" value="$(eval 'peg_in_hole.' + {'py': 'py', 'lua': 'lua'}[arg('task_language')])"/>
  <arg name="camera_fault" value="$(eval arg('fault')[len('camera_'):] + ':' + arg('fault_part') + ':' + str(arg('fault_scans')) if arg('fault').startswith('camera_') and not arg('fault_at') else '')"/>
  <arg name="bag" value="$(eval (arg('report_dir') + '/' + anon('peg') + '.bag') if arg('record') else '')"/>
  <arg name="rsi_port_hex" value="$(eval '%04X' % int(arg('rsi_port')))"/>
  <arg name="sim_devices" value="$(eval arg('sim') or not arg('connected'))"/>
  <arg name="use_sim_time" value="$(eval arg('sim') and arg('hardware') == 'integrator' and arg('free_running'))"/>

  <!-- staleness: the NetF/T stream is paced in wall time; a free-running ROS clock runs ahead of it -->
  <arg name="netft_input_max_age" value="$(eval 5.0 if arg('use_sim_time') else 1.0)" doc="[s] ROS time"/>
  <arg name="netft_driver_max_age" default="$(eval 2.0 if arg('sim_devices') else 0.2)"
       doc="[s] wall time: RDT data older than this is a sensor error (the driver latches it)"/>

  <!-- the controllers' parameters of an earlier launch on this master are cleared before these are set -->
  <group ns="etasl_controller_cmd" clear_params="true"/>
  <group ns="joint_state_controller" clear_params="true"/>
  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <param name="robot_description" textfile="$(find etasl_ros_control)/urdf/peg_cell.urdf"/>
  <rosparam command="load" file="$(find etasl_ros_control)/config/smach_peg.yaml" subst_value="true"/>

  <node name="jsc_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="joint_state_controller" clear_params="true"/>
  <node name="etasl_spawner" pkg="etasl_ros_control" type="spawner" output="screen" args="--timeout 60 etasl_controller_cmd" clear_params="true"/>
  <node name="speed" pkg="rostopic" type="rostopic" args="pub -l /etasl_controller_cmd/speed std_msgs/Float64 'data: $(arg speed)'" clear_params="true"/>
  <node name="robot_state_publisher" pkg="robot_state_publisher" type="robot_state_publisher" clear_params="true"/>

  <!-- gripper: simulator (Modbus TCP on loopback) + the real driver -->
  <node if="$(arg sim_devices)" name="robotiq_2f_simulator" pkg="etasl_ros_control" type="robotiq_2f_simulator"
        output="log" args="--port $(arg gripper_port)" clear_params="true"/>
  <node name="robotiq_2f_driver" pkg="etasl_ros_control" type="robotiq_2f_driver" output="log" clear_params="true">
    <param name="transport" value="$(arg gripper_transport)"/>
    <param name="address" value="$(arg gripper_address)"/>
    <param name="port" value="$(arg gripper_port)"/>
    <param name="device" value="$(arg gripper_device)"/>
    <param name="timeout" value="1.0"/>   <!-- [s] Modbus reply timeout: one slow reply is no fault -->
    <!-- [Hz] status poll / command write: the sequence starts the next motion on the status (gOBJ), so the
         poll period is dead time per gripper action (20 Hz: ~50 ms each); a 3-register read is ~2 ms at 115200 bit/s -->
    <param name="rate" value="100"/>
  </node>

  <!-- force/torque: simulator (RDT over UDP on loopback) + the real driver -->
  <node if="$(arg sim_devices)" name="netft_simulator" pkg="etasl_ros_control" type="netft_simulator"
        output="log" args="--port $(arg netft_port)" clear_params="true"/>
  <node name="netft_driver" pkg="etasl_ros_control" type="netft_driver" output="log" clear_params="true">
    <param name="address" value="$(arg netft_address)"/>
    <param name="port" value="$(arg netft_port)"/>
    <param name="frame_id" value="ft_frame"/>
    <param name="max_age" value="$(arg netft_driver_max_age)"/>
    <param name="rate" value="250"/>   <!-- [Hz] one record per control cycle -->
    <remap from="netft_data" to="/etasl_controller_cmd/netft_data"/>
  </node>

  <!-- scene + camera (simulated world), glue to the device simulators, pose republisher -->
  <group if="$(arg sim_devices)">
    <node name="scene_simulator" pkg="etasl_ros_control" type="scene_simulator" output="log" clear_params="true">
      <param name="peg_set" value="$(arg peg_set)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="physics" value="$(arg physics)"/>
      <param name="max_input_age" value="$(arg scene_max_input_age)"/>
      <param name="noise" value="$(arg noise)"/>
      <param name="grasp_residual" value="$(arg grasp_residual)"/>
      <param name="camera_prefix" value="$(arg camera_prefix)"/>
      <param name="scan_rate_hz" value="$(eval 20.0 if arg('scan_source') == 'camera' else 0.0)"/>   <!-- camera: it streams -->
      <param name="camera_fault" value="$(arg camera_fault)"/>
      <rosparam param="missing_pegs" subst_value="true">$(arg missing_pegs)</rosparam>
    </node>
    <node name="sim_bridge" pkg="etasl_ros_control" type="sim_bridge" output="log" clear_params="true"/>
  </group>
  <node name="pose_republisher" pkg="etasl_ros_control" type="pose_republisher" output="log" clear_params="true">
    <param name="controller" value="etasl_controller_cmd"/>
    <param name="camera_prefix" value="/camera/averaged"/>
    <param name="rate_hz" value="0"/>
    <remap from="~active_group" to="/etasl_controller_cmd/active_groups"/>
  </node>

  <!-- after the devices, before the sequence and the report: roslaunch stops nodes in reverse order, so the
       report and the sequence end first (the report still reads the control node and the robot), then the
       control loop and the simulated robot, then the devices: no controller sees a device that already
       stopped as a stale input or a lost robot -->
  <!-- robot (sim): the RSI simulator behind the real driver -->
  <node if="$(eval arg('sim') and arg('hardware') == 'kuka_rsi')" name="kuka_rsi_simulator" pkg="etasl_ros_control"
        type="kuka_rsi_simulator" output="log"
        launch-prefix="bash -c 'until grep -qi &quot;:$(arg rsi_port_hex) 0\{8\}:0000 07&quot; /proc/net/udp; do sleep 0.1; done; sleep 1; exec &quot;$0&quot; &quot;$@&quot;'" clear_params="true">
    <!-- like the KRL program, RSI starts once the host is listening (its UDP port is bound) -->
    <param name="host" value="127.0.0.1"/>
    <param name="port" value="$(arg rsi_port)"/>
    <param name="mode" value="$(arg rsi_sim_mode)"/>
    <param name="ipoc_step" value="$(arg rsi_sim_ipoc_step)"/>
    <param name="burst_length" value="$(arg rsi_burst_length)"/>   <!-- fault injection: lost datagrams -->
    <param name="burst_period" value="$(arg rsi_burst_period)"/>
    <!-- same CPU as the driver's I/O process: a stall of that CPU freezes robot and host alike -->
    <param name="cpu" value="$(arg rsi_cpu)" type="str"/>
    <param name="shared_cpu" value="$(eval str(arg('rsi_cpu')) != '-1')"/>
  </node>
  <!-- robot: control node (hardware + controller manager + 250 Hz loop) -->
  <node name="etasl_control_node" pkg="etasl_ros_control" type="etasl_control_node" output="screen" required="true" clear_params="true">
    <param name="hardware" value="$(arg hardware)"/>
    <param name="realtime" value="$(eval not arg('use_sim_time'))"/>
    <param name="joint_limits_file" value="$(find etasl_ros_control)/config/joint_limits.yaml"/>
    <param name="rt_priority" value="$(eval 0 if arg('use_sim_time') else arg('rt_priority'))"/>   <!-- free-running: never sleeps, no SCHED_FIFO -->
    <rosparam param="rsi" subst_value="true">{mode: $(arg rsi_mode), bind_host: $(arg rsi_bind), bind_port: $(arg rsi_port), robot_host: '$(arg rsi_robot_host)', auto_reconnect: $(arg rsi_auto_reconnect), io_process: $(arg rsi_io_process), io_cpu: '$(arg rsi_cpu)'}</rosparam>
  </node>

  <!-- the sequence and the run report -->
  <node name="peg_sequence" pkg="etasl_ros_control" type="peg_sequence" output="screen" clear_params="true">
    <param name="n_pegs" value="$(arg n_pegs)"/>
    <param name="n_scans" value="$(arg n_scans)"/>
    <param name="camera_prefix" value="$(arg camera_prefix)"/>
    <param name="averaged_prefix" value="/camera/averaged"/>
    <param name="scan_source" value="$(arg scan_source)"/>
    <param name="scan_service" value="/scene_simulator/scan"/>
    <param name="scan_timeout" value="$(arg scan_timeout)"/>
    <param name="bias_service" value="/netft_driver/bias"/>
    <param name="stop_service" value="/etasl_control_node/stop"/>
    <param name="stage_timeout" value="$(arg stage_timeout)"/>
    <param name="hardware_timeout" value="$(arg hardware_timeout)"/>
    <param name="start_delay" value="1.0"/>
    <!-- the world's judge: the scene simulator confirms each grasp and insertion (none on a real cell) -->
    <param name="scene_state_topic" value="$(eval '/scene_simulator/state' if arg('sim_devices') else '')"/>
  </node>
  <!-- exit_on_done: run_report ends the launch like a Ctrl-C once the report is written (not required="true":
       that ends it with a red "REQUIRED process has died!") -->
  <node name="run_report" pkg="etasl_ros_control" type="run_report" output="screen" clear_params="true">
    <param name="report_dir" value="$(arg report_dir)"/>
    <param name="latest" value="$(arg latest)"/>
    <param name="wrench_topic" value="/etasl_controller_cmd/netft_data"/>
    <param name="exit_on_done" value="$(arg exit_on_done)"/>
    <param name="bag" value="$(arg bag)"/>   <!-- named in report.json ('' without record) -->
    <!-- which figures apply: rsi_sim (RSI simulator), rsi_robot (a real KR C4) or integrator -->
    <param name="harness" value="$(eval 'integrator' if arg('hardware') == 'integrator' else ('rsi_sim' if arg('sim') else 'rsi_robot'))"/>
  </node>

  <node if="$(eval arg('fault') != '')" name="fault_injector" pkg="etasl_ros_control" type="fault_injector" output="screen" clear_params="true">
    <param name="fault" value="$(arg fault)"/>
    <param name="fault_at" value="$(arg fault_at)"/>
    <param name="part" value="$(arg fault_part)"/>
    <param name="scans" value="$(arg fault_scans)"/>
    <param name="duration" value="$(arg fault_duration)"/>
    <param name="detail" value="$(eval {'missing_peg': 'missing_pegs ' + str(arg('missing_pegs')), 'rsi_burst': 'RSI bursts of %s datagrams every %s cycles' % (arg('rsi_burst_length'), arg('rsi_burst_period'))}.get(arg('fault'), ''))"/>
  </node>

  <node if="$(arg record)" name="record" pkg="rosbag" type="record"
        args="-O $(arg bag) /joint_states /etasl_controller_cmd/e_event /etasl_controller_cmd/active_groups /etasl_controller_cmd/netft_data /scene_simulator/state /peg_sequence/state /tf /tf_static" clear_params="true"/>
  <node if="$(eval arg('plot') and arg('plot_tool') == 'live_plot')" name="live_plot" pkg="etasl_ros_control"
        type="live_plot" output="log" clear_params="true">
    <param name="joint_limits_file" value="$(find etasl_ros_control)/config/joint_limits.yaml"/>
    <param name="output" value="$(arg report_dir)/live_plot.png"/>
    <remap from="~wrench" to="/etasl_controller_cmd/netft_data"/>
    <remap from="~active_groups" to="/etasl_controller_cmd/active_groups"/>
  </node>
  <node if="$(eval arg('plot') and arg('plot_tool') == 'rqt_plot')" name="plot" pkg="rqt_plot" type="rqt_plot"
        args="/joint_states/velocity[0] /joint_states/velocity[1] /joint_states/velocity[2] /joint_states/velocity[3] /joint_states/velocity[4] /joint_states/velocity[5]" clear_params="true"/>
  <node if="$(arg rviz)" name="rviz" pkg="rviz" type="rviz" args="-d $(find etasl_ros_control)/config/peg.rviz" clear_params="true"/>
</launch>
