"""Scene simulator node (``sim:=true``): pegs, bar, camera scans, grasp, contact wrench.

Robot pose: the node computes forward kinematics itself (pinocchio on the
package URDF) from ``/joint_states``, so it needs no robot_state_publisher
and sees the same joint sample the controller saw. The node only converts
messages: input checks, fault rule, grasp and physics are
:class:`etasl_ros_control.devices.scene_plant.ScenePlant`.

:ROS Parameters:
    ``~layout`` (str, package ``config/peg_layout.yaml``): cell layout.
    ``~urdf`` (str, package ``urdf/kr6r900sixx.urdf``): robot model for FK.
    ``~seed`` (int, layout seed), ``~noise`` (bool, layout), ``~peg_set`` (str, layout).
    ``~grasp_residual`` (bool, = ``~noise``): the gripper's centring residual (layout
        ``grasp.precision_mm`` / ``tilt_precision_deg``); off, the V-groove centres exactly.
    ``~rate_hz`` (float, 50): scene update, wrench, TF and state rate.
    ``~scan_rate_hz`` (float, 0): periodic scans (0: only on ``~scan``).
    ``~camera_prefix`` (str, ``/camera/parts``): scans go to ``<prefix>/<part>``.
    ``~joint_states_topic`` (str, ``/joint_states``): the robot's joint positions (a world outside
        the host's launch takes the robot's own, e.g. ``/kuka_rsi_simulator/joint_states``).
    ``~gripper_topic`` (str, ``/Robotiq2FGripperRobotInput``): the gripper's state (or the
        gripper simulator's own ``/robotiq_2f_simulator/status``).
    ``~max_input_age`` (float, s, 0.5): joint states older than this (monotonic
        wall time since the last good one) stop the node with ``error: ...``.
    ``~max_consecutive_faults`` (int, 25): bad joint states in a row -> error.
    ``~physics`` (str, ``rules``): who judges contact, ``rules`` or ``mujoco`` (the engine, 1 ms steps
    in a thread against wall time; docs/scene.md).
    ``~missing_pegs`` (list of int, []): fault injection: these pegs (1..5) are not in the
        rack; the camera does not report them and the gripper closes on nothing there.
    ``~camera_fault`` (str, ''): fault injection from the first scan on: ``kind:part[:scans]``
        (comma separated), ``nan`` (NaN pose) or ``jump`` (+10 cm along camera x) on that
        part for the next ``scans`` scans (0 or omitted: every scan), e.g. ``jump:peg_1:2``.

:Topics:
    in: ``/joint_states`` (sensor_msgs/JointState), ``/Robotiq2FGripperRobotInput``
    (etasl_ros_control/Robotiq2FGripper_robot_input), ``~camera_fault`` (std_msgs/String,
    same syntax as the parameter: replaces the camera faults from the next scan on; '' clears;
    a bad spec is logged and ignored), ``~stall`` (std_msgs/Bool, fault injection: True freezes the
    world, nothing is published until False), ``~fail`` (std_msgs/String, fault injection: puts the
    scene in ``error: <text>`` until ``~restart``).
    out: ``<prefix>/<part>`` (geometry_msgs/PoseStamped in the camera frame),
    ``~contact_wrench`` (geometry_msgs/WrenchStamped in ``ft_frame``: wrench on the
    tool by the scene, torque about the ft_frame origin), ``~state`` (std_msgs/String
    JSON, latched), ``~status`` (std_msgs/String), ``/joint_states`` (finger_joint from
    gPO), TF ``<base> -> peg_1..peg_5`` (true peg frames).

:Services:
    ``~scan`` (std_srvs/Trigger): publish one noisy scan of every part.
    ``~restart`` (std_srvs/Trigger): clear an error (explicit restart).
    ``~reset_scene`` (std_srvs/Trigger): pegs back in the rack (but the missing ones), a peg in the
        gripper taken out, the next draws (reset k: seed ``~seed + k``); the camera faults stay. Answer
        (success): JSON ``{resets, seed, dropped, states}`` (``states``: each peg's state before).
        Refused (success false, the scene unchanged) while the scene is in error (``~restart``
        first) or frozen (``~stall``). Between runs of one stack (``bench/soak.py``), not a relaunch.
"""
from __future__ import annotations

import json
import time

from ..launching import ros_shutting_down


def _make_plant():
    """The plant from the node's parameters (layout, FK, seed, faults); (plant, layout)."""
    import rospy

    from ..devices.peg_geometry import load_layout
    from ..devices.scene_plant import ScenePlant, exact_grasp, parse_peg_numbers
    from ..devices.scene_sim import ToolKinematics
    overrides = {}
    if rospy.has_param("~peg_set"):
        overrides["peg_set"] = rospy.get_param("~peg_set")
    layout = load_layout(rospy.get_param("~layout", "") or None, overrides)
    noise = bool(rospy.get_param("~noise", layout.camera.noise))
    if not bool(rospy.get_param("~grasp_residual", noise)):
        layout = exact_grasp(layout)
    plant = ScenePlant(layout, ToolKinematics(rospy.get_param("~urdf", "") or None),
                       seed=int(rospy.get_param("~seed", layout.seed)), noise=noise,
                       missing=parse_peg_numbers(rospy.get_param("~missing_pegs", [])),
                       camera_fault=rospy.get_param("~camera_fault", ""),
                       max_input_age_s=float(rospy.get_param("~max_input_age", 0.5)),
                       max_consecutive_faults=int(rospy.get_param("~max_consecutive_faults", 25)),
                       physics=str(rospy.get_param("~physics", "rules")))
    rospy.on_shutdown(plant.stop)
    return plant, layout


def _pose_msg(T, stamp, frame: str):
    from geometry_msgs.msg import PoseStamped

    from ..control.ros_messages import fill_pose
    m = PoseStamped()
    m.header.stamp, m.header.frame_id = stamp, frame
    fill_pose(m.pose, T)
    return m


def _transform_msg(T, stamp, parent: str, child: str):
    from geometry_msgs.msg import TransformStamped

    from ..control.ros_messages import fill_transform
    tr = TransformStamped()
    tr.header.stamp, tr.header.frame_id, tr.child_frame_id = stamp, parent, child
    fill_transform(tr.transform, T)
    return tr


class SceneNode:
    """The ROS side of the scene simulator: publishers, the periodic step and the hooks."""

    def __init__(self, plant, layout, prefix: str):
        import rospy
        import tf2_ros
        from geometry_msgs.msg import PoseStamped, WrenchStamped
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        self.plant, self.layout = plant, layout
        self.stalled = False
        self.pub_parts = {n: rospy.Publisher(f"{prefix}/{n}", PoseStamped, queue_size=50) for n in plant.part_names()}
        self.pub_wrench = rospy.Publisher("~contact_wrench", WrenchStamped, queue_size=5)
        self.pub_state = rospy.Publisher("~state", String, queue_size=1, latch=True)
        self.pub_status = rospy.Publisher("~status", String, queue_size=1, latch=True)
        self.pub_fingers = rospy.Publisher("/joint_states", JointState, queue_size=5)
        self.tfb = tf2_ros.TransformBroadcaster()
        self.wrench = WrenchStamped()
        self.wrench.header.frame_id = "ft_frame"

    def publish_scan(self) -> int:
        import rospy
        if self.stalled:
            return 0
        stamp = rospy.Time.now()
        scan = self.plant.scan()
        for name, T in scan.items():
            self.pub_parts[name].publish(_pose_msg(T, stamp, self.layout.camera.frame))
        return len(scan)

    def on_camera_fault(self, msg) -> None:
        import rospy

        from ..exceptions import InputError
        try:
            faults = self.plant.set_camera_faults(msg.data)
        except InputError as exc:
            rospy.logerr(f"scene_simulator: camera fault ignored: {exc}")
            return
        rospy.logwarn("scene_simulator: camera faults now %s", [f.spec() for f in faults])

    def on_stall(self, msg) -> None:
        import rospy
        self.stalled = bool(msg.data)
        rospy.logwarn("scene_simulator: fault injection: %s", "world frozen, nothing published" if self.stalled
                      else "world running again")

    def on_fail(self, msg) -> None:
        import rospy
        self.plant.fail(msg.data or "fault injected")
        rospy.logwarn(f"scene_simulator: fault injection: {self.plant.status()}")

    def tick(self, _evt) -> None:
        import rospy
        if self.stalled:
            return
        try:
            self.publish(self.plant.step(time.monotonic()), rospy.Time.now())
        except Exception as exc:  # nothing raises out of the loop
            if ros_shutting_down():
                return            # publishers close at shutdown: not a scene fault
            self.plant.fail(f"scene update failed: {exc}")
            rospy.logerr_throttle(5.0, f"scene_simulator: {exc}")

    def scan_tick(self, _evt) -> None:
        """Periodic scan (``~scan_rate_hz``); publishers close at shutdown, which is no scene fault."""
        import rospy
        try:
            self.publish_scan()
        except Exception as exc:  # nothing raises out of a timer
            if not ros_shutting_down():
                rospy.logerr_throttle(5.0, f"scene_simulator: scan failed: {exc}")

    def publish(self, out, now) -> None:
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        if out.wrench_ft is not None:
            self.wrench.header.stamp = now
            f, t = self.wrench.wrench.force, self.wrench.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in out.wrench_ft)
            self.pub_wrench.publish(self.wrench)
        self.tfb.sendTransform([_transform_msg(T, now, self.layout.base_frame, name) for name, T in out.T_base_pegs])
        if out.state_json is not None:
            self.pub_state.publish(String(out.state_json))
            self.pub_status.publish(String(out.status))
        if out.finger_position_m is not None:
            js = JointState()
            js.header.stamp = now
            js.name = ["finger_joint", "right_finger_joint"]
            js.position = [out.finger_position_m] * 2
            self.pub_fingers.publish(js)


def main() -> None:
    import rospy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, String
    from std_srvs.srv import Trigger, TriggerResponse

    from ..msg import Robotiq2FGripper_robot_input

    rospy.init_node("scene_simulator")
    plant, layout = _make_plant()
    rate_hz = float(rospy.get_param("~rate_hz", 50.0))
    scan_rate_hz = float(rospy.get_param("~scan_rate_hz", 0.0))
    prefix = rospy.get_param("~camera_prefix", "/camera/parts").rstrip("/")
    if plant.missing_pegs or plant.camera_faults:
        rospy.logwarn("scene_simulator: fault injection: missing pegs %s, camera faults %s",
                      plant.missing_pegs, [f.spec() for f in plant.camera_faults])
    node = SceneNode(plant, layout, prefix)

    def on_scan(_req) -> TriggerResponse:
        if node.stalled:
            return TriggerResponse(success=False, message="scene frozen (fault injection)")
        n = node.publish_scan()
        return TriggerResponse(success=True, message=f"scan {plant.scans}: {n} part poses in {layout.camera.frame}")

    def on_restart(_req) -> TriggerResponse:
        plant.restart()
        return TriggerResponse(success=True, message="restarted")

    def on_reset_scene(_req) -> TriggerResponse:
        from ..exceptions import InputError
        if node.stalled:
            return TriggerResponse(success=False, message="scene frozen (fault injection): publish False on "
                                                          "~stall first, then ~reset_scene")
        try:
            done = plant.reset_scene()
        except InputError as exc:       # refused: the scene stays as it was and keeps serving
            rospy.logwarn(f"scene_simulator: reset refused: {exc}")
            return TriggerResponse(success=False, message=str(exc))
        rospy.loginfo("scene_simulator: scene reset %d (seed %d): pegs in the rack%s", done["resets"], done["seed"],
                      f", {done['dropped']} taken from the gripper" if done["dropped"] else "")
        return TriggerResponse(success=True, message=json.dumps(done))

    rospy.Subscriber(rospy.get_param("~joint_states_topic", "/joint_states"), JointState,
                     lambda m: plant.on_joints(m.name, m.position, time.monotonic()), queue_size=5)
    rospy.Subscriber(rospy.get_param("~gripper_topic", "/Robotiq2FGripperRobotInput"), Robotiq2FGripper_robot_input,
                     lambda m: plant.on_gripper(m.gACT, m.gPR, m.gOBJ, m.gPO), queue_size=5)
    rospy.Subscriber("~camera_fault", String, node.on_camera_fault, queue_size=2)
    rospy.Subscriber("~stall", Bool, node.on_stall, queue_size=2)
    rospy.Subscriber("~fail", String, node.on_fail, queue_size=2)
    rospy.Service("~scan", Trigger, on_scan)
    rospy.Service("~restart", Trigger, on_restart)
    rospy.Service("~reset_scene", Trigger, on_reset_scene)
    rospy.Timer(rospy.Duration(1.0 / rate_hz), node.tick)
    if scan_rate_hz > 0:
        rospy.Timer(rospy.Duration(1.0 / scan_rate_hz), node.scan_tick)
    rospy.spin()
