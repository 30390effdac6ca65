"""``cad_to_task robot_scene``: the assembly's parts in front of a robot, moved by its gripper and judged by the
mates (the ROS adapter of :mod:`..cad.runs.robot_scene`; parameters and topics are documented there)."""
from __future__ import annotations

import json
import math
import threading

import numpy as np

__all__ = ["main"]


def _pose_msg(T: np.ndarray):
    from geometry_msgs.msg import Pose

    from ..control.ros_messages import fill_pose
    return fill_pose(Pose(), T)


def _camera_base_offset(rospy) -> np.ndarray:
    """``~camera_base_offset`` [m, base frame of the robot]: added to the reported pose of the reference part only
    (a camera calibration error: the task then places every part off by it; the judge must see that)."""
    v = rospy.get_param("~camera_base_offset", [0.0, 0.0, 0.0])
    try:
        off = np.array([float(x) for x in v], dtype=float)
    except (TypeError, ValueError):
        off = np.zeros(0)
    if off.shape != (3,) or not np.all(np.isfinite(off)) or np.linalg.norm(off) > 0.1:
        raise ValueError(f"~camera_base_offset must be [dx, dy, dz] in m, finite, under 0.1 m; got {v!r} "
                         "(the launch arg camera_base_offset, default [0, 0, 0])")
    return off


def _origin_yaw(rospy, asm, dirs) -> float:
    """``~origin_yaw`` [rad] about the robot base's z, or ``auto`` (default): no part inserted towards the robot."""
    from ..cad.runs.robot_scene import reachable_yaw
    v = rospy.get_param("~origin_yaw", "auto")
    if v == "auto":
        return reachable_yaw(asm, {p: d.insertion for p, d in dirs.items()})
    try:
        yaw = float(v)
    except (TypeError, ValueError):
        yaw = math.nan
    if not math.isfinite(yaw):
        raise ValueError(f"~origin_yaw must be an angle in rad or 'auto'; got {v!r} (the launch arg origin_yaw)")
    return yaw


def _wire(rospy, asm, scene, fk, lock: threading.Lock, st: dict) -> dict:
    """Publishers, the camera service and the joint-state / gripper subscribers; returns the publishers."""
    from geometry_msgs.msg import Pose, PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String
    from std_srvs.srv import Trigger, TriggerResponse
    from visualization_msgs.msg import MarkerArray

    from ..devices.scene_sim import gripper_closed
    from ..msg import Robotiq2FGripper_robot_input
    controller = rospy.get_param("~controller", "etasl_controller_cmd")
    prefix = rospy.get_param("~camera_prefix", "/camera/parts").rstrip("/")
    frame = rospy.get_param("~frame_id", "base_link")
    base_offset = _camera_base_offset(rospy)
    cam = {n: rospy.Publisher(f"{prefix}/{n}", PoseStamped, queue_size=5) for n in asm.components}
    inputs = {n: rospy.Publisher(f"/{controller}/{n}_frame", Pose, queue_size=1, latch=True) for n in asm.components}

    def on_scan(_req) -> TriggerResponse:
        stamp = rospy.Time.now()
        with lock:
            ps = {n: T.copy() for n, T in scene.poses.items()}
        ps[asm.base][:3, 3] += base_offset
        for n, T in ps.items():
            m = PoseStamped()
            m.header.stamp, m.header.frame_id, m.pose = stamp, frame, _pose_msg(T)
            cam[n].publish(m)
            inputs[n].publish(m.pose)
        return TriggerResponse(success=True, message=f"{len(ps)} part poses in {frame}")

    def on_js(m) -> None:
        if len(m.position) == len(m.name) and m.name:
            with lock:
                st["names"], st["q"] = list(m.name), list(m.position)

    def on_gripper(m) -> None:
        with lock:
            closed = gripper_closed(m.gACT, m.gPR, m.gOBJ, 128, st["closed"])
            if closed != st["closed"] and st["q"] is not None:
                # the fingers close / open now: catch or let go of the part with the tool where it is now, not at
                # the scene loop's next tick (up to 20 ms later the sequence has the tool lifting: 0.3 mm at 3 m/s^2)
                scene.update(fk(st["names"], st["q"]), closed)
            st["closed"] = closed
    rospy.Subscriber("/joint_states", JointState, on_js, queue_size=5)
    rospy.Subscriber("/Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, on_gripper, queue_size=5)
    rospy.Service("~scan", Trigger, on_scan)
    return {"frame": frame,
            "obj": rospy.Publisher("/robotiq_2f_simulator/object_position", Float64, queue_size=1, latch=True),
            "state": rospy.Publisher("~state", String, queue_size=1, latch=True),
            "markers": rospy.Publisher("~markers", MarkerArray, queue_size=1, latch=True)}


def _run(rospy, asm, scene, fk, lock: threading.Lock, st: dict, pubs: dict) -> None:
    """The scene loop: the held part follows the tool; the object position and the state when they change."""
    from std_msgs.msg import Float64, String

    from ..cad.runs.preview import _markers
    counts = float(rospy.get_param("~object_counts", 120.0))      # finger position on the part [0..255]
    rate = rospy.Rate(float(rospy.get_param("~rate_hz", 50.0)))
    last_text, last_obj = None, None
    while not rospy.is_shutdown():
        with lock:
            if st["q"] is not None:
                T_tool = fk(st["names"], st["q"])
                scene.update(T_tool, st["closed"])
                obj = counts if scene.attached or scene.object_at(T_tool) else math.nan
            else:
                obj = math.nan
            text = json.dumps(scene.state())
            ps = {n: T.copy() for n, T in scene.poses.items()}
        if last_obj is None or not (obj == last_obj or (math.isnan(obj) and math.isnan(last_obj))):
            pubs["obj"].publish(Float64(obj))
            last_obj = obj
        if text != last_text:
            pubs["state"].publish(String(text))
            pubs["markers"].publish(_markers(asm, ps, pubs["frame"], rospy.Time.now()))
            last_text = text
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


def main() -> None:
    import rospy

    from ..cad.analysis.pipeline import import_assembly
    from ..cad.runs.preview import start_poses
    from ..cad.runs.robot_scene import RobotScene, ToolFk
    from ..kinematics.chain import tool_link_of
    rospy.init_node("cad_robot_scene")
    im = import_assembly(rospy.get_param("~mates"))       # the planned order, base and directions
    asm, dirs = im.asm, im.directions
    W = np.eye(4)
    W[:3, 3] = rospy.get_param("~origin", [0.45, 0.0, 0.05])
    yaw = _origin_yaw(rospy, asm, dirs)
    W[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    rospy.loginfo("cad_robot_scene: reference part '%s' at %s, yaw %.4f rad", asm.base, list(W[:3, 3]), yaw)
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    poses = {asm.base: W @ Tb_inv @ asm.components[asm.base].T_asm_comp}
    poses.update(start_poses(asm, dirs, W, int(rospy.get_param("~seed", 1))))
    scene = RobotScene(asm, poses)
    urdf = rospy.get_param("/robot_description")
    tool = rospy.get_param("~tool_link", "") or tool_link_of(urdf)
    fk = ToolFk(urdf, tool, rospy.get_param("~base_link", ""))
    lock = threading.Lock()
    st = {"names": None, "q": None, "closed": False}
    pubs = _wire(rospy, asm, scene, fk, lock, st)
    _run(rospy, asm, scene, fk, lock, st, pubs)
