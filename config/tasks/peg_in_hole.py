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

Groups (``global.`` prefix), the geometric3 mates that make their motion rows
and the e_event payload their monitor publishes after ``exit`` (the payload is also the
activate command the engine applies in that cycle; task/monitors.py). Every Cartesian group is
``place()``: ``Concentric`` (tip line (``p_tip``, tip z) onto the peg/hole
axis, ``alignment=ALIGNED``: tip z along the peg frame's z, resp. along the
hole's z into the hole) plus the axial position as a point-plane mate on the
plane through the peg tip / hole entry whose normal is that axis
(``Distance_point_plane`` with the standoff as distance, ``side=ANTI_ALIGNED``
= before the tip / entry, ``ALIGNED`` = into the hole; ``Coincident_point_plane``
for standoff 0):

==================== ============================================================ =====================================
group                motion (mates; monitor helper)                               monitor payload when done
==================== ============================================================ =====================================
pickup_lineup_i      tip ``pickup_height`` above peg i, axes aligned:             ``-global.pickup_lineup_i +global.pickup_closein_i``
                     Concentric + Distance_point_plane (ANTI_ALIGNED);
                     ``distance_point_point`` < ``via_tol``
pickup_closein_i     tip onto peg i's tip (grasp pose): Concentric +              ``-global.pickup_closein_i +global.hold``
                     Coincident_point_plane; ``distance_point_point`` < ``grasp_tol``
lift_i               straight up to ``lift_height`` above the grasp pose:         ``-global.lift_i +global.insertion_lineup_i``
                     Concentric + Distance_point_plane (ANTI_ALIGNED); as above
insertion_lineup_i   tip ``approach_height`` above hole i, axes aligned:          ``-global.insertion_lineup_i +global.insert_i``
                     Concentric + Distance_point_plane (ANTI_ALIGNED);
                     ``distance_point_line``, ``distance_point_plane``,
                     ``angle_line_line`` each under its tolerance
insert_i             along the hole axis to ``depth_target``, force-capped:       ``-global.insert_i +global.hold`` (depth reached)
                     Concentric (weight ``insert_lateral_weight``) +              ``-global.insert_i +global.insertion_lineup_i``
                     Distance_point_plane (ALIGNED, ``insert_vmax``);             (force cap: back to line-up = retry)
                     ``distance_point_plane`` < ``depth_tol``
                     (``search``) axial load > ``contact_force`` with the peg's   ``-global.insert_i +global.search_i``
                     tip < ``contact_depth`` deep (on the surface): the search
                     (``compliant_insert``) Coincident_point_line instead of      (``compliant_timeout``: back to
                     Concentric, moment rows turn the tool about the tip, the     line-up = retry)
                     peg's depth to the target at ``compliant_vmax`` under
                     ``compliant_push`` (``insert_compliant``)
search_i             spiral (``search_pitch``, ``search_speed``) on the entry      ``-global.search_i +global.insert_i`` (found:
                     plane around the tip's position at activation, Concentric     ``search_found_depth`` deep; insert_i's
                     to the moving point + a force row pushing ``search_push``    axis is latched at the tip's position)
                     on the surface                                               ``-global.search_i +global.insertion_lineup_i``
                                                                                  (spiral beyond ``search_radius``, force cap)
retract_i            up the hole axis to ``retract_height`` above the entry:      ``-global.retract_i +global.pickup_lineup_<i+1>``
                     Concentric + Distance_point_plane (ANTI_ALIGNED)             (i = 5: ``-global.retract_5 +global.home``)
home                 joints to (0, -90, 90, 0, 90, 0) deg (joint rows, no mate)   ``-global.home +global.hold``
hold                 keep the tip frame latched at activation (one Frame row      (none)
                     set: a full 6-DOF latch is not a mate relation)
==================== ============================================================ =====================================

The hard ``gripper_above_table`` inequality is the ``signed_distance_point_plane``
of link ``ee`` from the table-top plane (normal +z), >= ``gripper_clearance``.

The sequence (``etasl_ros_control.sequence.peg``) closes/opens the gripper
while ``hold`` is active and then activates ``-global.hold +global.lift_i`` /
``-global.hold +global.retract_i``.

Control laws: every mate row uses the solver's ``time_optimal`` law
(sign(e) min(vmax, K|e|, sqrt(2 amax |e|))), passed through geometric3's
``controller`` / ``max_velocity`` / ``max_acceleration``, with a Cartesian
speed cap above what the joints can do, so the in-QP joint velocity/acceleration
limits (Listing 7.1) set the pace; ``K`` is high so the exponential tail is
short. One Concentric has one cap for its position rows [m/s, m/s^2] and its
alignment rows (Gibbs vector, |g| = tan(theta/2), so vmax = 1.0 /s, amax = 3.0
/s^2 on g is 2 rad/s, 6 rad/s^2 on the angle: the old separate rotation caps).
Concentric's lateral rows are the 3-row (rank 2) projection across the axis;
during ``insert_i`` its weight (``insert_lateral_weight`` = 200, it also weighs
the alignment rows) makes the axial row yield while the joints accelerate, which
keeps the lateral error at the entry plane <= 0.003 mm (noise off; 50, the
value of the former separate lateral rows, gave 0.006 mm).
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
from etasl_ros_control.geometric3 import (ALIGNED, ANTI_ALIGNED, Coincident_point_line, Coincident_point_plane,
                                          Concentric,
                                          Distance_point_plane, angle_line_line, distance_point_line,
                                          distance_point_plane, distance_point_point, signed_distance_point_plane)

DEFAULTS = {
    "layout": None,               # peg_layout.yaml path (None: package default)
    "urdf": None,                 # robot URDF if ctx.robot_description is empty
    "n_pegs": 5,
    "pickup_height": 0.045,       # [m] tip above the peg's tip at pickup line-up: the open pads' lower
                                  # ends (89 mm above the tip) clear the 120 mm peg's top by 14 mm, so
                                  # they come down around it and never sweep into it sideways (MuJoCo)
    "lift_height": 0.045,         # [m] lift above the grasp pose
    "approach_height": 0.005,     # [m] tip above the hole entry at insertion line-up
    "retract_height": 0.02,       # [m] tip above the hole entry after retract
    "gripper_clearance": 0.06,    # [m] hard lower bound of link ee above the table top
    "K": 40.0,                    # [1/s] gain of the linear tail (times speed)
    "vmax": 1.0,                  # [m/s] Cartesian cap (above the joints' capability); [1/s] on the Gibbs rows
    "amax": 3.0,                  # [m/s^2] deceleration of the time-optimal law; [1/s^2] on the Gibbs rows
    "insert_vmax": 0.15,          # [m/s] axial speed while inserting
    "insert_amax": 2.0,           # [m/s^2]
    "insert_lateral_weight": 200.0,  # Concentric outweighs the axial row while the joints accelerate
    "home_deg": [0.0, -90.0, 90.0, 0.0, 90.0, 0.0],
    "joint_vmax": 1.1, "joint_amax": 9.0,    # home law caps [rad/s], [rad/s^2] (QP limits bind first)
    # monitor thresholds
    "via_tol": 0.003,             # [m] via points (line-ups, lift, retract) blend into the next group
    "grasp_tol": 5e-6,            # [m] close-in done (the peg is held where the fingers close)
    "lineup_lateral_tol": 3e-6,   # [m] insertion line-up: distance of the tip from the hole axis
    "lineup_axial_tol": 5e-4,     # [m] insertion line-up: along the hole axis
    "lineup_tilt_tol": 2e-5,      # [rad] insertion line-up: angle between tip and hole axes
    "depth_tol": 1e-5,            # [m] insert done
    "home_tol": 1e-3,             # [rad]
    # force
    "force_cap": 40.0,            # [N] axial load that stops the insertion
    "force_limit": 48.0,          # [N] in-QP limit of the load (above the cap)
    "contact_stiffness": 2.0e4,   # [N/m] model stiffness of the force constraint
    "K_force": 60.0,              # [1/s]
    "payload_mass": 1.2,          # [kg] gripper + peg below the sensor (gravity compensation)
    # force-guided search (when the tip meets the surface outside the chamfer)
    "search": True,               # off: a blocked tip only ends by the force cap
    "contact_force": 30.0,        # [N] axial load that means "on the surface" (above an h6 fit's friction) ...
    "contact_depth": 0.25e-3,     # [m] ... while the peg's tip (robot tip less the compliance's give,
                                  # f_ax / contact_stiffness) is less deep than this
    "search_push": 5.0,           # [N] axial push on the surface during the spiral
    "search_pitch": 0.6e-3,       # [m] radial step per turn (below the chamfers' capture)
    "search_speed": 0.01,         # [m/s] path speed along the spiral
    "search_radius": 3.0e-3,      # [m] spiral radius at which the search gives up (retry from line-up)
    "search_found_depth": 0.8e-3,  # [m] tip depth below the entry that means "found: in the hole"
    # compliant insertion (the physics world's, on with ``compliant_insert``): insert_i turns the tool
    # about the peg's tip with the moment the world exerts there (force rows on the tip's tilt, an
    # admittance of K_force / insert_rot_stiffness [rad/s per N m]) instead of holding the line-up's
    # orientation rigidly, pushes at most ``compliant_push`` (under the cap: a wedged peg gets the time to
    # turn into line), moves at ``compliant_vmax``, ends when the peg's tip (robot tip less the
    # compliance's give) is at the depth target, and retries from the line-up after ``compliant_timeout``
    "compliant_insert": False,
    "compliant_vmax": 0.03,       # [m/s] axial speed (0.15 m/s meets the chamfer faster than the tool springs yield)
    "compliant_push": 35.0,       # [N] in-QP limit of the axial load (above contact_force, below force_cap)
    "compliant_timeout": 3.0,     # [s] insert_i without reaching the depth: back to the line-up (a retry)
    "compliant_depth_tol": 1e-4,  # [m] insert done: the peg's tip this close to the depth target
    "insert_rot_stiffness": 12000.0,  # [N m/rad] model stiffness of the moment rows: loop gain
                                      # K_force dt k_env / this <= 0.14 for a peg wedged 15 mm deep (k_env ~ 7e3 N m/rad)
}

#: [m] tip within this of the grasp pose: the fingers (ee, grasp_from_tip 0.105 m above the tip) are 5 mm
#: below the top of the 0.12 m peg, i.e. around it; the pickup_closein_i_around monitor publishes fingers_around_i
CLOSE_RADIUS = 0.010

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
p_tip, z_tip = origin(T_tip), unit_z(rotation(T_tip))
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


def _mate_kw(vmax=None, amax=None):
    """Common mate arguments: gain, time-optimal law and its caps (vmax [unit/s], amax [unit/s^2])."""
    return dict(context=ctx, K=K, controller="time_optimal", max_velocity=P["vmax"] if vmax is None else vmax,
                max_acceleration=P["amax"] if amax is None else amax)


def place(name, ref_p, axis, standoff, axial_vmax=None, axial_amax=None, weight=1.0):
    """Mates: tip axis concentric with the axis through ``ref_p``, tip ``standoff`` [m] along ``axis``.

    ``Concentric`` (tip z ALIGNED with ``axis``, tip on the line (ref_p, axis)) and, for the axial
    position, ``Distance_point_plane`` from the plane through ``ref_p`` with normal ``axis``
    (side ALIGNED for standoff > 0, i.e. in the axis direction, ANTI_ALIGNED for < 0) or
    ``Coincident_point_plane`` for standoff 0. Returns the goal point [m] (base frame).
    """
    Concentric(name=f"{name}.concentric", weight=weight, point_a=ref_p, dir_a=axis, point_b=p_tip, dir_b=z_tip,
               alignment=ALIGNED, **_mate_kw())
    kw = _mate_kw(axial_vmax, axial_amax)
    if standoff == 0.0:
        Coincident_point_plane(name=f"{name}.plane", point_a=p_tip, point_b=ref_p, dir_b=axis, **kw)
    else:
        Distance_point_plane(name=f"{name}.plane", point_a=p_tip, point_b=ref_p, dir_b=axis,
                             distance=abs(standoff), side=ALIGNED if standoff > 0 else ANTI_ALIGNED, **kw)
    return ref_p + axis * standoff


def search_group(i, ph, zh, xh, yh, f_ax, depth):
    """Rows and monitors of ``search_i``: an Archimedean spiral on the entry plane around the tip's
    position at activation, at ``search_speed`` along the path, pushing ``search_push`` [N] on the
    surface (force row, the insert's latched bias); found (tip ``search_found_depth`` deep) ->
    ``insert_i`` again (its axis latched at the found position); spiral beyond ``search_radius`` or
    the force cap -> back to ``insertion_lineup_i`` (a retry)."""
    t0 = ctx.latch(ctx.time)
    tau0 = 0.02                                   # [s] start a little way out (no infinite start rate)
    theta = sqrt(4.0 * _math.pi * P["search_speed"] * (ctx.time - t0 + tau0) / P["search_pitch"])
    r = P["search_pitch"] / (2.0 * _math.pi) * theta
    p_act = vector(ctx.latch(coord_x(p_tip)), ctx.latch(coord_y(p_tip)), ctx.latch(coord_z(p_tip)))
    centre = p_act - zh * dot(p_act - ph, zh)
    target = centre + xh * (r * cos(theta)) + yh * (r * sin(theta))
    Concentric(name=f"search_{i}.concentric", point_a=target, dir_a=zh, point_b=p_tip, dir_b=z_tip,
               alignment=ALIGNED, weight=P["insert_lateral_weight"], **_mate_kw())
    ctx.constraint(name=f"search_{i}_push", model=depth * P["contact_stiffness"], meas=f_ax,
                   target=P["search_push"], K=P["K_force"], weight=10.0)
    theta_max = 2.0 * _math.pi * P["search_radius"] / P["search_pitch"]
    t_max = theta_max ** 2 * P["search_pitch"] / (4.0 * _math.pi * P["search_speed"]) - tau0
    ctx.monitor(name=f"search_{i}_found", expr=depth, upper=P["search_found_depth"],
                actionname="exit", argument=f"-global.search_{i} +global.insert_{i}")
    ctx.monitor(name=f"search_{i}_give_up", expr=ctx.time - t0, upper=t_max,
                actionname="exit", argument=f"-global.search_{i} +global.insertion_lineup_{i}")
    ctx.monitor(name=f"search_{i}_force_cap", expr=f_ax, upper=P["force_cap"],
                actionname="exit", argument=f"-global.search_{i} +global.insertion_lineup_{i}")


def insert_compliant(i, ref, zh, R_ft, f_ax, depth):
    """Rows and monitors of ``insert_i`` with ``compliant_insert``: the tip on the insertion axis
    (``Coincident_point_line``, weight ``insert_lateral_weight``); the peg's tip depth (robot tip less
    the compliance's give f_ax / contact_stiffness) to ``depth_target`` at ``compliant_vmax``; the axial
    load under ``compliant_push``; two moment rows: the tip's tilt about the tool's x and y axes (latched
    at activation) follows the moment the world exerts about the tip, M_tip = M_ft - r x F (r: ft_frame
    -> tip along z, bias latched at activation), d(k tilt)/dt = K_force M_tip. Done: the peg's tip within
    ``compliant_depth_tol`` of the target; ``compliant_timeout`` -> back to the line-up (a retry)."""
    Coincident_point_line(name=f"insert_{i}.axis", weight=P["insert_lateral_weight"], point_a=p_tip, point_b=ref,
                          dir_b=zh, **_mate_kw())
    depth_peg = depth - f_ax / P["contact_stiffness"]
    ctx.constraint(name=f"insert_{i}.depth", model=depth, meas=depth_peg, target=depth_target, K=K,
                   controller="time_optimal", max_velocity=P["compliant_vmax"], max_acceleration=P["insert_amax"])
    ctx.constraint(name=f"insert_{i}_force_limit", model=depth * P["contact_stiffness"], meas=f_ax,
                   target_upper=P["compliant_push"], K=P["K_force"], weight=10.0)
    lever = dot(p_tip - origin(T_ft), unit_z(R_ft))            # [m] ft_frame -> tip along the tool axis
    f, m = netft.force, netft.torque
    m_x = coord_x(m) + lever * coord_y(f)                      # moment about the tip, ft_frame axes [N m]
    m_y = coord_y(m) - lever * coord_x(f)
    ux, uy = unit_x(R_ft), unit_y(R_ft)
    x0 = vector(ctx.latch(coord_x(ux)), ctx.latch(coord_y(ux)), ctx.latch(coord_z(ux)))
    y0 = vector(ctx.latch(coord_x(uy)), ctx.latch(coord_y(uy)), ctx.latch(coord_z(uy)))
    k = P["insert_rot_stiffness"]
    # a tilt about x0 turns z towards -y0, about y0 towards +x0
    ctx.constraint(name=f"insert_{i}_moment_x", model=-k * dot(z_tip, y0), meas=-(m_x - ctx.latch(m_x)),
                   target=0.0, K=P["K_force"], weight=10.0)
    ctx.constraint(name=f"insert_{i}_moment_y", model=k * dot(z_tip, x0), meas=-(m_y - ctx.latch(m_y)),
                   target=0.0, K=P["K_force"], weight=10.0)
    ctx.monitor(name=f"insert_{i}_done", expr=abs_(depth_peg - depth_target), lower=P["compliant_depth_tol"],
                actionname="exit", argument=f"-global.insert_{i} +global.hold")
    t0 = ctx.latch(ctx.time)
    ctx.monitor(name=f"insert_{i}_timeout", expr=ctx.time - t0, upper=P["compliant_timeout"],
                actionname="exit", argument=f"-global.insert_{i} +global.insertion_lineup_{i}")


# global: gripper above the table (hard) ----------------------------------------
ctx.constraint(name="gripper_above_table",
               expr=signed_distance_point_plane(origin(T_ee), vector(0.0, 0.0, layout.table_top_z),
                                                vector(0.0, 0.0, 1.0)),
               target_lower=P["gripper_clearance"], priority=1, K=10.0)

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
    pp, zp = origin(Pg), unit_z(rotation(Pg))
    H = hole_frames[i - 1]
    ph, zh = origin(H), unit_z(rotation(H))
    nxt = f"pickup_lineup_{i + 1}" if i < N else "home"

    with ctx.group(f"pickup_lineup_{i}"):
        goal = place(f"pickup_lineup_{i}", pp, zp, -P["pickup_height"])
        ctx.monitor(name=f"pickup_lineup_{i}_done", expr=distance_point_point(p_tip, goal), lower=P["via_tol"],
                    actionname="exit", argument=f"-global.pickup_lineup_{i} +global.pickup_closein_{i}")

    with ctx.group(f"pickup_closein_{i}"):
        goal = place(f"pickup_closein_{i}", pp, zp, 0.0)
        ctx.monitor(name=f"pickup_closein_{i}_done", expr=distance_point_point(p_tip, goal),
                    lower=P["grasp_tol"],
                    actionname="exit", argument=f"-global.pickup_closein_{i} +global.hold")
        # the peg is between the fingers (no switch): the sequence starts closing the gripper
        ctx.monitor(name=f"pickup_closein_{i}_around", expr=distance_point_point(p_tip, goal),
                    lower=P.get("close_radius", CLOSE_RADIUS), actionname=f"fingers_around_{i}")

    with ctx.group(f"lift_{i}"):
        goal = place(f"lift_{i}", pp, zp, -P["lift_height"])
        ctx.monitor(name=f"lift_{i}_done", expr=distance_point_point(p_tip, goal), lower=P["via_tol"],
                    actionname="exit", argument=f"-global.lift_{i} +global.insertion_lineup_{i}")

    with ctx.group(f"insertion_lineup_{i}"):
        goal = place(f"insertion_lineup_{i}", ph, zh, -P["approach_height"])
        score = _max(distance_point_line(p_tip, ph, zh) / P["lineup_lateral_tol"],
                     distance_point_plane(p_tip, goal, zh) / P["lineup_axial_tol"],
                     angle_line_line(z_tip, zh) / P["lineup_tilt_tol"])
        ctx.monitor(name=f"insertion_lineup_{i}_done", expr=score, lower=1.0,
                    actionname="exit", argument=f"-global.insertion_lineup_{i} +global.insert_{i}")

    with ctx.group(f"insert_{i}"):
        # the insertion axis goes through the tip's lateral position at activation: the line-up's after
        # a line-up (within lineup_lateral_tol), the found position after a search
        p_act = vector(ctx.latch(coord_x(p_tip)), ctx.latch(coord_y(p_tip)), ctx.latch(coord_z(p_tip)))
        ref = p_act - zh * dot(p_act - ph, zh)
        R_ft = rotation(T_ft)
        # axial load on the tool [N], >0 when pushing in: bias latched at activation, gravity compensated
        g_ft = transpose(R_ft) * vector(0.0, 0.0, -9.81 * P["payload_mass"])   # payload weight in ft_frame
        fz_meas = coord_z(netft.force)
        fz_bias = ctx.latch(fz_meas)
        gz_bias = ctx.latch(coord_z(g_ft))
        f_ax = -(fz_meas - fz_bias) + (coord_z(g_ft) - gz_bias)
        depth = signed_distance_point_plane(p_tip, ph, zh)
        if P["compliant_insert"]:
            insert_compliant(i, ref, zh, R_ft, f_ax, depth)
        else:
            goal = place(f"insert_{i}", ref, zh, depth_target, axial_vmax=P["insert_vmax"],
                         axial_amax=P["insert_amax"], weight=P["insert_lateral_weight"])
            ctx.constraint(name=f"insert_{i}_force_limit", model=depth * P["contact_stiffness"], meas=f_ax,
                           target_upper=P["force_limit"], K=P["K_force"], weight=10.0)
            ctx.monitor(name=f"insert_{i}_done", expr=distance_point_plane(p_tip, goal, zh), lower=P["depth_tol"],
                        actionname="exit", argument=f"-global.insert_{i} +global.hold")
        ctx.monitor(name=f"insert_{i}_force_cap", expr=f_ax, upper=P["force_cap"],
                    actionname="exit", argument=f"-global.insert_{i} +global.insertion_lineup_{i}")
        if P["search"]:
            # on the surface: load above contact_force while the peg's tip is not yet contact_depth deep
            depth_peg = depth - f_ax / P["contact_stiffness"]
            on_surface = minimum(f_ax / P["contact_force"],
                                 1.0 + (P["contact_depth"] - depth_peg) / P["contact_depth"])
            ctx.monitor(name=f"insert_{i}_contact", expr=on_surface, upper=1.0,
                        actionname="exit", argument=f"-global.insert_{i} +global.search_{i}")

    if P["search"]:
        with ctx.group(f"search_{i}"):
            search_group(i, ph, zh, unit_x(rotation(H)), unit_y(rotation(H)), f_ax, depth)

    with ctx.group(f"retract_{i}"):
        goal = place(f"retract_{i}", ph, zh, -P["retract_height"])
        ctx.monitor(name=f"retract_{i}_done", expr=distance_point_point(p_tip, goal), lower=P["via_tol"],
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
