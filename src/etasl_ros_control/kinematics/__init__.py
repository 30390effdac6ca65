"""Kinematics of URDF robots: forward kinematics as expressions (``urdf``), the serial chain to a tool
link (``chain``) and numeric forward kinematics with pinocchio (``pinocchio_fk``, the one pinocchio
wrapper). May import exceptions, rotations and expressions.
"""
