# Field-identical to controller_manager_msgs/ControllerState (same md5sum).
string name
string state
string type
HardwareInterfaceResources[] claimed_resources
