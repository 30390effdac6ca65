# Field-identical to controller_manager_msgs/HardwareInterfaceResources.
# Type of hardware interface
string hardware_interface
# List of resources belonging to the hardware interface
string[] resources
