# ros_control joint_limits for the KUKA KR6 R900 sixx, in rad, rad/s, rad/s^2.
# Velocity/acceleration: thesis Listing 7.1 (0.1 x the rated axis speed, 10 rad/s^2),
# with the has_*_limits flags ros_control needs (without them it loads no limits).
# Position: the URDF's limits (kuka_experimental kr6r900sixx, deg converted to rad).
# One source for both the engine's in-QP bounds and the hardware-side saturation.
joint_limits:
  joint_a1:
    has_position_limits: true
    min_position: -2.9670597283903604  # -170 deg
    max_position: 2.9670597283903604  # 170 deg
    has_velocity_limits: true
    max_velocity: 0.6283185307179586
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
  joint_a2:
    has_position_limits: true
    min_position: -3.3161255787892263  # -190 deg
    max_position: 0.7853981633974483  # 45 deg
    has_velocity_limits: true
    max_velocity: 0.5235987755982989
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
  joint_a3:
    has_position_limits: true
    min_position: -2.0943951023931953  # -120 deg
    max_position: 2.722713633111154  # 156 deg
    has_velocity_limits: true
    max_velocity: 0.6283185307179586
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
  joint_a4:
    has_position_limits: true
    min_position: -3.2288591161895095  # -185 deg
    max_position: 3.2288591161895095  # 185 deg
    has_velocity_limits: true
    max_velocity: 0.6649704450098396
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
  joint_a5:
    has_position_limits: true
    min_position: -2.0943951023931953  # -120 deg
    max_position: 2.0943951023931953  # 120 deg
    has_velocity_limits: true
    max_velocity: 0.6771877497737998
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
  joint_a6:
    has_position_limits: true
    min_position: -6.1086523819801535  # -350 deg
    max_position: 6.1086523819801535  # 350 deg
    has_velocity_limits: true
    max_velocity: 1.0733774899765127
    has_acceleration_limits: true
    max_acceleration: 10.0
    has_jerk_limits: false
    has_effort_limits: false
