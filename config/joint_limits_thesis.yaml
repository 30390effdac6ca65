# Thesis Listing 7.1 verbatim (no has_*_limits flags): ros_control would load no
# limits from it; this stack accepts it with a warning. Kept for that test.
joint_limits:
  joint_a1:
    max_velocity: 0.6283185307179586
    max_acceleration: 10.0
  joint_a2:
    max_velocity: 0.5235987755982989
    max_acceleration: 10.0
  joint_a3:
    max_velocity: 0.6283185307179586
    max_acceleration: 10.0
  joint_a4:
    max_velocity: 0.6649704450098396
    max_acceleration: 10.0
  joint_a5:
    max_velocity: 0.6771877497737998
    max_acceleration: 10.0
  joint_a6:
    max_velocity: 1.0733774899765127
    max_acceleration: 10.0
