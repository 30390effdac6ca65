# Peg-in-hole cell layout (KUKA KR6 R900 sixx, thesis 6.5 / 7.3).
# Read by etasl_ros_control.devices.peg_geometry.load_layout, the URDF
# generator (urdf/generate.py), the scene simulator and the pose republisher.
# Poses are in the robot base frame (base_link) unless stated: xyz [m],
# rpy [rad] (URDF convention: fixed-axis roll x, pitch y, yaw z).
# Tolerances are in mm / deg (suffix), converted to SI on load.
# Reachability of every pick/place pose with the tool pointing down is
# checked by test/test_urdf.py.
base_frame: base_link
robot_base: {xyz: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}   # world -> base_link

table:
  top_z: 0.0                   # table top in base_link [m] (robot on the table)
  center_xy: [0.55, 0.0]       # [m]
  size: [0.6, 0.9, 0.04]       # x, y, thickness [m]

# Bar (block) frame: on the top face, at one end of the centre line, x along
# the bar, z up. Hole i (1..5) entry at bar * (first_hole_x + (i-1) pitch, 0, 0),
# hole frame z into the hole (rpy pi, 0, 0 relative to the bar).
bar:
  pose: {xyz: [0.62, -0.125, 0.04], rpy: [0.0, 0.0, 1.5707963267948966]}
  size: [0.25, 0.04, 0.04]     # length (x), width (y), height (below the frame) [m]
  n_holes: 5
  first_hole_x: 0.025          # [m]
  hole_pitch: 0.05             # [m]

# Peg rack: frame on the top face at one end, x along the rack, z up; slot i
# at rack * (first_slot_x + (i-1) pitch, 0, 0), slot frame z down into the slot.
# Pegs stand tip down with the tip at the slot bottom.
rack:
  pose: {xyz: [0.45, -0.125, 0.03], rpy: [0.0, 0.0, 1.5707963267948966]}
  size: [0.25, 0.05, 0.03]
  n_slots: 5
  first_slot_x: 0.025
  slot_pitch: 0.05
  slot_depth: 0.015
  slot_diameter: 0.022

peg:
  length: 0.12                 # [m]
  grasp_from_tip: 0.105        # ee -> peg tip along the peg axis [m] (interfaces.md peg point)
  set: h6                      # set in the rack: loose | d9 | h6

# Diameter bands [min, max] in mm (interfaces.md "Peg-in-hole tolerances");
# every hole / peg diameter is drawn uniformly within its band with `seed`.
# The thesis gives the loose set as a plain 19.6 mm.
tolerances_mm:
  hole_H9: [20.000, 20.052]
  loose: [19.6, 19.6]
  d9: [19.883, 19.935]
  h6: [19.987, 20.000]

insertion:
  chamfer_mm: 0.5              # on pegs and holes (thesis 7.3)
  hole_depth_mm: 20.0
  depth_target_mm: 15.0
  depth_tolerance_mm: 1.0      # pass if |depth - target| <= this (the 1e-3 insert monitor)
  compliance_allowance_mm: 0.05  # flex of gripper and robot in the jam rule (gripper precision figure)

grasp:
  lateral_tolerance_mm: 5.0    # V-groove capture radius
  axial_tolerance_mm: 10.0
  tilt_tolerance_deg: 5.0
  precision_mm: 0.05           # 1-sigma centring residual per axis (2F-85 repeatability)
  tilt_precision_deg: 0.05
  close_request_min: 128       # gPR >= this and gOBJ in {2, 3}: closed

contact:                       # force model for the NetF/T simulator (docs/scene.md)
  stiffness_N_per_m: 2.0e4
  lateral_stiffness_N_per_m: 5.0e4
  friction_coefficient: 0.2
  fit_friction_N: 25.0         # thesis Fig. 6.13: about 25 N on h6 pegs
  fit_reference_clearance_mm: 0.03

# Simulated Zivid One + matching: PoseStamped in `frame`; extrinsic is the
# camera pose in base_link (T_base_camera), 1.1 m above the table looking down.
camera:
  frame: camera_frame
  extrinsic: {xyz: [0.55, 0.0, 1.1], rpy: [3.141592653589793, 0.0, -1.5707963267948966]}
  sigma_mm: 0.2                # per axis, per scan (about +-0.41 mm at 95 %)
  sigma_deg: 0.05
  noise: true

seed: 1
