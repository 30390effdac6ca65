# Field-identical to robotiq_2f_gripper_control/Robotiq2FGripper_robot_input.
# gACT activation echo, gGTO go-to echo, gSTA status (3 = activation complete),
# gOBJ object detection (0 moving, 1/2 contact opening/closing, 3 at position),
# gFLT fault code, gPR position request echo, gPO position, gCU current.
uint8 gACT
uint8 gGTO
uint8 gSTA
uint8 gOBJ
uint8 gFLT
uint8 gPR
uint8 gPO
uint8 gCU
