"""Peg-in-hole task (thesis chapters 6-7) for the KUKA KR6 R900 sixx, rebuilt for speed.

Runs with ``ctx`` and the expression functions in its globals (see
``etasl_ros_control.task.loader``). Optional global ``task_params`` (dict)
overrides :data:`DEFAULTS`; the geometry (hole frames in the bar frame, table
height, depth target) comes from the single definitions in
``etasl_ros_control.devices.peg_geometry`` / ``config/peg_layout.yaml``.

Frames (all in ``base_link``):
    * ``T_tip``: the robot's ``peg_tip`` link (URDF): where a grasped peg's tip
      is, z along the peg axis out of the gripper.
    * ``peg<i>_frame`` (input): peg frame (tip centre, z towards the tip).
    * ``block_frame`` (input): bar frame (top face at one end, x along the bar,
      z up); hole i = block * T_bar_hole_i (entry centre, z into the hole).

Groups (``global.`` prefix) and the e_event payload their monitor publishes
(the payload is also the activate command the engine applies in that cycle):

==================== ======================================================= =====================================
group                motion                                                  monitor payload when done
==================== ======================================================= =====================================
pickup_lineup_i      tip ``pickup_height`` above peg i, axes aligned          ``-global.pickup_lineup_i +global.pickup_closein_i``
pickup_closein_i     tip onto peg i's tip (grasp pose)                       ``-global.pickup_closein_i +global.hold``
lift_i               straight up to ``lift_height`` above the grasp pose     ``-global.lift_i +global.insertion_lineup_i``
insertion_lineup_i   tip ``approach_height`` above hole i, axes aligned      ``-global.insertion_lineup_i +global.insert_i``
insert_i             along the hole axis to ``depth_target``, force-capped   ``-global.insert_i +global.hold`` (depth reached)
                                                                             ``-global.insert_i +global.insertion_lineup_i``
                                                                             (force cap: back to line-up = retry)
retract_i            up the hole axis to ``retract_height`` above the entry ``-global.retract_i +global.pickup_lineup_<i+1>``
                                                                             (i = 5: ``-global.retract_5 +global.home``)
home                 joints to (0, -90, 90, 0, 90, 0) deg                    ``-global.home +global.hold``
hold                 keep the tip frame latched at activation                (none)
==================== ======================================================= =====================================

The sequence (``etasl_ros_control.sequence.peg``) closes/opens the gripper
while ``hold`` is active and then activates ``-global.hold +global.lift_i`` /
``-global.hold +global.retract_i``.

Control laws: every Cartesian row uses the solver's ``time_optimal`` law
(sign(e) min(vmax, K|e|, sqrt(2 amax |e|))) with a Cartesian speed cap above
what the joints can do, so the in-QP joint velocity/acceleration limits
(Listing 7.1) set the pace; ``K`` is high so the exponential tail is short.
The ``speed`` input scales every K (the original's "speed multiplies the
gains"); the caps vmax/amax are compile-time constants of the solver.

Force: ``netft_data`` is the NetF/T wrench on the tool in ``ft_frame`` (the
sensor's frame; z along tool0 z = the peg axis). During ``insert_i`` the axial
load is ``f_ax = -(Fz - Fz_bias) - gravity change``: the bias is latched when
``insert_i`` is activated (above the hole, before contact), the gravity of
gripper + peg (``payload_mass``) is compensated for the orientation change
since then. A soft inequality (model: ``contact_stiffness`` * depth, meas:
``f_ax``, both along the peg axis) keeps the load under ``force_limit``; a
monitor stops the insertion when ``f_ax`` exceeds ``force_cap`` before the
depth is reached.
"""
import math as _math

import casadi as _ca

from etasl_ros_control.devices.peg_geometry import invert_transform as _inv_T, load_layout as _load_layout
from etasl_ros_control.expressions.types import Rotation as _Rotation

DEFAULTS = {
    "layout": None,               # peg_layout.yaml path (None: package default)
    "urdf": None,                 # robot URDF if ctx.robot_description is empty
    "n_pegs": 5,
    "pickup_height": 0.03,        # [m] tip above the peg's tip at pickup line-up
    "lift_height": 0.045,         # [m] lift above the grasp pose
    "approach_height": 0.005,     # [m] tip above the hole entry at insertion line-up
    "retract_height": 0.02,       # [m] tip above the hole entry after retract
    "gripper_clearance": 0.06,    # [m] hard lower bound of link ee above the table top
    "K": 40.0,                    # [1/s] gain of the linear tail (times speed)
    "vmax": 1.0,                  # [m/s] Cartesian cap (above the joints' capability)
    "amax": 3.0,                  # [m/s^2] Cartesian deceleration of the time-optimal law
    "vmax_rot": 2.0, "amax_rot": 6.0,        # [rad/s], [rad/s^2] orientation rows
    "insert_vmax": 0.15,          # [m/s] axial speed while inserting
    "insert_amax": 2.0,           # [m/s^2]
    "insert_lateral_weight": 50.0,  # lateral rows outweigh the axial one while the joints accelerate
    "home_deg": [0.0, -90.0, 90.0, 0.0, 90.0, 0.0],
    "joint_vmax": 1.1, "joint_amax": 9.0,    # home law caps [rad/s], [rad/s^2] (QP limits bind first)
    # monitor thresholds
    "via_tol": 0.003,             # [m] via points (line-ups, lift, retract) blend into the next group
    "grasp_tol": 5e-6,            # [m] close-in done (the peg is held where the fingers close)
    "lineup_lateral_tol": 3e-6,   # [m] insertion line-up: lateral
    "lineup_axial_tol": 5e-4,     # [m] insertion line-up: along the hole axis
    "lineup_tilt_tol": 2e-5,      # [rad] insertion line-up: axis misalignment (row value)
    "depth_tol": 1e-5,            # [m] insert done
    "home_tol": 1e-3,             # [rad]
    # force
    "force_cap": 40.0,            # [N] axial load that stops the insertion
    "force_limit": 48.0,          # [N] in-QP limit of the load (above the cap)
    "contact_stiffness": 2.0e4,   # [N/m] model stiffness of the force constraint
    "K_force": 60.0,              # [1/s]
    "payload_mass": 1.2,          # [kg] gripper + peg below the sensor (gravity compensation)
}

P = dict(DEFAULTS)
P.update(globals().get("task_params", None) or {})

layout = _load_layout(P["layout"])
N = int(P["n_pegs"])
if N < 1 or N > layout.n_holes:
    raise ValueError(f"n_pegs must be in 1..{layout.n_holes}, got {N}")
T_bar_holes = [_inv_T(layout.T_base_bar) @ T for T in layout.T_base_holes]
depth_target = layout.insertion.depth_target

# robot --------------------------------------------------------------------
if ctx.robot_description:
    robot = ctx.robot()
else:
    import os as _os
    _urdf = P["urdf"] or _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "..", "..", "urdf",
                                       "kr6r900sixx.urdf")
    robot = ctx.robot(_urdf)
T_tip = robot.frame("peg_tip", "base_link")
T_ee = robot.frame("ee", "base_link")
T_ft = robot.frame("ft_frame", "base_link")
q = ctx.robot_variables

# inputs -------------------------------------------------------------------
speed = ctx.create_input("speed", "Scalar", 1.0)
peg_frames = [ctx.create_input(f"peg{i}_frame", "Frame", layout.T_base_peg_in_slot(i - 1))
              for i in range(1, 6)]
block = ctx.create_input("block_frame", "Frame", layout.T_base_bar)
netft = ctx.create_input("netft_data", "Wrench")

K = speed * P["K"]
hole_frames = [block * constant(T) for T in T_bar_holes]

# outputs ------------------------------------------------------------------
ctx.output("ee_frame", T_ee)
for i, H in enumerate(hole_frames, start=1):
    ctx.output(f"peg_hole_{i}", H)
ctx.output("netft_transform", T_ft)


def _max(*xs):
    m = xs[0]
    for x in xs[1:]:
        m = conditional(m - x, m, x)
    return m


def place(name, goal_p, goal_R, lat_v=None, ax_v=None, ax_a=None, ax_K=None, lat_w=1.0):
    """Rows: tip position onto goal_p (lateral x/y and axial z of goal_R), tip z along goal z.

    Returns (e_x, e_y, e_z, r_x, r_y): the row expressions [m, -] for monitors.
    """
    xg, yg, zg = unit_x(goal_R), unit_y(goal_R), unit_z(goal_R)
    e = origin(T_tip) - goal_p
    ex, ey, ez = dot(e, xg), dot(e, yg), dot(e, zg)
    R = rotation(T_tip)
    rx, ry = dot(unit_x(R), zg), dot(unit_y(R), zg)
    lv = P["vmax"] if lat_v is None else lat_v
    for lbl, x in (("x", ex), ("y", ey)):
        ctx.constraint(name=f"{name}_lat_{lbl}", expr=x, target=0.0, K=K, weight=lat_w,
                       controller="time_optimal", max_velocity=lv, max_acceleration=P["amax"])
    ctx.constraint(name=f"{name}_axial", expr=ez, target=0.0, K=K if ax_K is None else ax_K, weight=1.0,
                   controller="time_optimal", max_velocity=P["vmax"] if ax_v is None else ax_v,
                   max_acceleration=P["amax"] if ax_a is None else ax_a)
    for lbl, x in (("x", rx), ("y", ry)):
        ctx.constraint(name=f"{name}_axis_{lbl}", expr=x, target=0.0, K=K, weight=0.5,
                       controller="time_optimal", max_velocity=P["vmax_rot"], max_acceleration=P["amax_rot"])
    return ex, ey, ez, rx, ry


def dist3(ex, ey, ez):
    return sqrt(ex * ex + ey * ey + ez * ez + 1e-18)


# global: gripper above the table (hard) ----------------------------------------
ctx.constraint(name="gripper_above_table", expr=coord_z(origin(T_ee)),
               target_lower=layout.table_top_z + P["gripper_clearance"], priority=1, K=10.0)

# hold: keep the tip frame latched at activation ---------------------------------
with ctx.group("hold"):
    flat = T_tip.flat()
    lat = [ctx.latch(Scalar(flat[k])) for k in range(12)]
    R_hold = _Rotation(_ca.reshape(_ca.vertcat(*[l.sx for l in lat[:9]]), 3, 3))
    p_hold = vector(lat[9], lat[10], lat[11])
    ctx.constraint(name="hold", expr=T_tip, target=Frame(R_hold, p_hold), K=K, weight=1.0,
                   controller="time_optimal", max_velocity=0.2, max_acceleration=2.0)

for i in range(1, N + 1):
    Pg = peg_frames[i - 1]
    Rp, pp = rotation(Pg), origin(Pg)
    zp = unit_z(Rp)
    H = hole_frames[i - 1]
    Rh, ph = rotation(H), origin(H)
    zh = unit_z(Rh)
    nxt = f"pickup_lineup_{i + 1}" if i < N else "home"

    with ctx.group(f"pickup_lineup_{i}"):
        ex, ey, ez, _, _ = place(f"pickup_lineup_{i}", pp - zp * P["pickup_height"], Rp)
        ctx.monitor(name=f"pickup_lineup_{i}_done", expr=dist3(ex, ey, ez), lower=P["via_tol"],
                    actionname="exit", argument=f"-global.pickup_lineup_{i} +global.pickup_closein_{i}")

    with ctx.group(f"pickup_closein_{i}"):
        ex, ey, ez, _, _ = place(f"pickup_closein_{i}", pp, Rp)
        ctx.monitor(name=f"pickup_closein_{i}_done", expr=dist3(ex, ey, ez), lower=P["grasp_tol"],
                    actionname="exit", argument=f"-global.pickup_closein_{i} +global.hold")

    with ctx.group(f"lift_{i}"):
        ex, ey, ez, _, _ = place(f"lift_{i}", pp - zp * P["lift_height"], Rp)
        ctx.monitor(name=f"lift_{i}_done", expr=dist3(ex, ey, ez), lower=P["via_tol"],
                    actionname="exit", argument=f"-global.lift_{i} +global.insertion_lineup_{i}")

    with ctx.group(f"insertion_lineup_{i}"):
        ex, ey, ez, rx, ry = place(f"insertion_lineup_{i}", ph - zh * P["approach_height"], Rh)
        score = _max(abs_(ex) / P["lineup_lateral_tol"], abs_(ey) / P["lineup_lateral_tol"],
                     abs_(ez) / P["lineup_axial_tol"], abs_(rx) / P["lineup_tilt_tol"],
                     abs_(ry) / P["lineup_tilt_tol"])
        ctx.monitor(name=f"insertion_lineup_{i}_done", expr=score, lower=1.0,
                    actionname="exit", argument=f"-global.insertion_lineup_{i} +global.insert_{i}")

    with ctx.group(f"insert_{i}"):
        ex, ey, ez, _, _ = place(f"insert_{i}", ph + zh * depth_target, Rh, ax_v=P["insert_vmax"],
                                 ax_a=P["insert_amax"], lat_w=P["insert_lateral_weight"])
        # axial load on the tool [N], >0 when pushing in: bias latched at activation, gravity compensated
        R_ft = rotation(T_ft)
        g_ft = transpose(R_ft) * vector(0.0, 0.0, -9.81 * P["payload_mass"])   # payload weight in ft_frame
        fz_meas = coord_z(netft.force)
        fz_bias = ctx.latch(fz_meas)
        gz_bias = ctx.latch(coord_z(g_ft))
        f_ax = -(fz_meas - fz_bias) + (coord_z(g_ft) - gz_bias)
        depth = dot(origin(T_tip) - ph, zh)
        ctx.constraint(name=f"insert_{i}_force_limit", model=depth * P["contact_stiffness"], meas=f_ax,
                       target_upper=P["force_limit"], K=P["K_force"], weight=10.0)
        ctx.monitor(name=f"insert_{i}_done", expr=abs_(ez), lower=P["depth_tol"],
                    actionname="exit", argument=f"-global.insert_{i} +global.hold")
        ctx.monitor(name=f"insert_{i}_force_cap", expr=f_ax, upper=P["force_cap"],
                    actionname="exit", argument=f"-global.insert_{i} +global.insertion_lineup_{i}")

    with ctx.group(f"retract_{i}"):
        ex, ey, ez, _, _ = place(f"retract_{i}", ph - zh * P["retract_height"], Rh)
        ctx.monitor(name=f"retract_{i}_done", expr=dist3(ex, ey, ez), lower=P["via_tol"],
                    actionname="exit", argument=f"-global.retract_{i} +global.{nxt}")

with ctx.group("home"):
    home = [_math.radians(v) for v in P["home_deg"]]
    errs = []
    for j, (qj, hj) in enumerate(zip(q, home)):
        ctx.constraint(name=f"home_{ctx.joint_names[j]}", expr=qj, target=hj, K=K, weight=1.0,
                       controller="time_optimal", max_velocity=P["joint_vmax"], max_acceleration=P["joint_amax"])
        errs.append(abs_(qj - hj))
    ctx.monitor(name="home_done", expr=_max(*errs), lower=P["home_tol"], actionname="exit",
                argument="-global.home +global.hold")
