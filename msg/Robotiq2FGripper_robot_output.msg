# Field-identical to robotiq_2f_gripper_control/Robotiq2FGripper_robot_output.
# rACT activate, rGTO go to, rATR automatic release, rPR position request
# (0 open .. 255 closed), rSP speed, rFR force (all 0..255).
uint8 rACT
uint8 rGTO
uint8 rATR
uint8 rPR
uint8 rSP
uint8 rFR
