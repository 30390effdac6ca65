"""A generated task run and judged: offline, in the simulated cell, through the launch file, on ROS.

``sequence`` (a task's ``SEQUENCE`` run offline, free-floating), ``sim_run`` (robot mode against the
simulated peg cell, no ROS), ``sim_launch`` (``cad_assembly.launch`` on a robot, judged), ``ros_sequence``
(the SMACH machine of a generated task), ``preview`` (free-floating run drawn in rviz: start poses,
markers), ``robot_scene`` (the parts in front of any robot: grasp, carry, judge), ``placement`` (the
placement judge of a simulated run). May import every cad subpackage.
"""
