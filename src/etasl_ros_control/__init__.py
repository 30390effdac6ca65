"""etasl_ros_control: CAD mates to constraint-based robot control (eTaSL-style, in Python)."""
__version__ = "0.1.0"
