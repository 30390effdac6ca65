"""Pose republisher node: camera PoseStamped -> task input Pose, plus rviz markers.

:ROS Parameters:
    ``~controller`` (str, ``etasl_controller_cmd``): outputs go to ``/<controller>/<output>``.
    ``~target_frame`` (str, ``base_link``): frame of the published poses (tf2 transform).
    ``~camera_prefix`` (str, ``/camera/parts``): default inputs ``<prefix>/<part>``.
    ``~parts`` (list of dicts name/input/output/shape/size, optional): overrides the
        default peg_1..peg_5 -> peg1_frame..peg5_frame, bar -> block_frame.
    ``~max_age`` (float, s, 1.0): poses older than this on arrival are rejected.
    ``~input_future_tolerance`` (float, s, 0.1): poses stamped further ahead of ROS time are
        rejected (``future``); a zero stamp is accepted, counted (``unstamped``), WARNed once.
    ``~max_jump`` (float, m, 0.05) / ``~max_jump_angle`` (float, rad, 0.35).
    ``~max_consecutive_faults`` (int, 25): persistent fault -> ``error: <reason>``.
    ``~rate_hz`` (float, 10): republish the last good poses and markers (0: on input only).
    ``~markers_rate_hz`` (float, 5): republish the markers (the scene's true part poses move
        between scans; 0: only on input, group switches and the sequence's end).
    ``~truth_frames`` (bool, true): draw each part's true pose from TF frame ``<part name>``
        (the scene simulator broadcasts ``peg_i``) when it exists; the camera estimates are ghosts.
    ``~sequence_result_topic`` (str, ``/peg_sequence/result``): the sequence's result (JSON
        ``outcome``): the ``active:`` label says how it ended.
    ``~tf_timeout`` (float, s, 0.1).
    ``~layout`` (str, package ``config/peg_layout.yaml``): peg length, bar size, camera extrinsic.
    ``~publish_camera_tf`` (bool, true): broadcast the layout's camera extrinsic
        ``target_frame -> camera frame`` as a static transform.

:Topics:
    in: every part's PoseStamped; ``~active_group`` (std_msgs/String, remap it to the
    sequence's active-group topic); the sequence result; TF (true part poses).
    out: ``/<controller>/<output>`` (geometry_msgs/Pose,
    latched), ``~markers`` (visualization_msgs/MarkerArray), ``~status`` (std_msgs/String JSON).

:Services:
    ``~reset`` (std_srvs/Trigger): explicit restart (clears the error and last good poses).

The node converts messages and looks transforms up; filtering, status and markers are
:class:`etasl_ros_control.devices.pose_republisher.PoseRepublisher`.
"""
from __future__ import annotations

import json
from typing import Any

from ..launching import ros_shutting_down


def _parts(rospy, layout) -> list:
    from ..devices.pose_republisher import PartSpec, default_parts
    raw_parts = rospy.get_param("~parts", None)
    if raw_parts:
        return [PartSpec(p["name"], p["input"], p["output"], p.get("shape", "cylinder"),
                         tuple(p.get("size", (0.02, layout.peg_length)))) for p in raw_parts]
    return default_parts(layout.n_holes, rospy.get_param("~camera_prefix", "/camera/parts"),
                         layout.peg_length, layout.bar_size)


def _broadcast_camera(rospy, target: str, layout) -> Any:
    """The layout's camera extrinsic as a static transform (the broadcaster, kept alive by the caller)."""
    import tf2_ros
    from geometry_msgs.msg import TransformStamped

    from ..control.ros_messages import fill_transform
    st = tf2_ros.StaticTransformBroadcaster()
    msg = TransformStamped()
    msg.header.stamp = rospy.Time.now()
    msg.header.frame_id, msg.child_frame_id = target, layout.camera.frame
    fill_transform(msg.transform, layout.camera.T_base_camera)
    st.sendTransform(msg)
    return st


class _Node:
    """The node's ROS side: tf2 lookups, message conversion, publishing."""

    def __init__(self, rospy, rep, parts, target: str, controller: str, tf_timeout: float, truth_frames: bool):
        import tf2_ros
        from geometry_msgs.msg import Pose
        from std_msgs.msg import String
        from visualization_msgs.msg import Marker, MarkerArray
        self.rospy, self.rep, self.parts, self.target = rospy, rep, parts, target
        self.tf_timeout = rospy.Duration(tf_timeout)
        self.truth_frames = truth_frames
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)
        self.tf_errors = (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException)
        self.Pose, self.String, self.Marker, self.MarkerArray = Pose, String, Marker, MarkerArray
        self.outs = {p.name: rospy.Publisher(f"/{controller}/{p.output}", Pose, queue_size=1, latch=True)
                     for p in parts}
        self.pub_markers = rospy.Publisher("~markers", MarkerArray, queue_size=1, latch=True)
        self.pub_status = rospy.Publisher("~status", String, queue_size=1, latch=True)
        self.marker_types = {"cylinder": Marker.CYLINDER, "cube": Marker.CUBE, "text": Marker.TEXT_VIEW_FACING}
        self.warned_unstamped: set = set()

    def _lookup(self, frame: str, stamp, timeout):
        """T_target_frame (4x4) from tf2 at ``stamp`` (or the latest); None if unavailable."""
        import numpy as np

        from ..devices.pose_republisher import pose_to_matrix
        if frame == self.target:
            return np.eye(4)
        latest = self.rospy.Time(0)
        for at in ((stamp, latest) if stamp is not None else (latest,)):
            try:   # a scan stamped before the static extrinsic arrived: the latest
                tr = self.buffer.lookup_transform(self.target, frame, at, timeout)
                t, q = tr.transform.translation, tr.transform.rotation
                return pose_to_matrix((t.x, t.y, t.z), (q.x, q.y, q.z, q.w))
            except self.tf_errors:
                continue
        return None

    def truth(self) -> dict:
        """{part: T_target_part} of the parts whose true pose TF knows (the scene simulator's frames)."""
        if not self.truth_frames:
            return {}
        out = {}
        for p in self.parts:
            if self.buffer.can_transform(self.target, p.name, self.rospy.Time(0)):
                T = self._lookup(p.name, None, self.rospy.Duration(0))
                if T is not None:
                    out[p.name] = T
        return out

    def to_pose(self, T):
        from ..control.ros_messages import fill_pose
        return fill_pose(self.Pose(), T)

    def markers(self):
        from std_msgs.msg import ColorRGBA
        arr, now, Marker = self.MarkerArray(), self.rospy.Time.now(), self.Marker
        for spec in self.rep.markers(self.truth()):
            m = Marker()
            m.header.frame_id, m.header.stamp = self.target, now
            m.ns, m.id = spec.ns, spec.id
            if spec.kind == "delete":
                m.action = Marker.DELETE
            else:
                m.type = self.marker_types[spec.kind]
                m.pose = self.to_pose(spec.T_target_marker)
                m.scale.x, m.scale.y, m.scale.z = spec.scale
                m.color = ColorRGBA(*spec.rgba)
                m.text = spec.text
            arr.markers.append(m)
        return arr

    def publish_status(self) -> None:
        self.pub_status.publish(self.String(json.dumps(self.rep.status())))

    def publish_markers(self) -> None:
        try:
            self.pub_markers.publish(self.markers())
        except Exception as exc:  # noqa: BLE001 - a callback never raises
            if not ros_shutting_down():       # topics close at shutdown: no fault
                self.rospy.logerr_throttle(5.0, f"pose_republisher: markers: {exc}")

    def on_pose(self, msg, part) -> None:
        from ..devices.pose_republisher import pose_to_matrix
        p, q = msg.pose.position, msg.pose.orientation
        frame = msg.header.frame_id or self.target
        age = None if msg.header.stamp.is_zero() else (self.rospy.Time.now() - msg.header.stamp).to_sec()
        if age is None and part.name not in self.warned_unstamped:
            self.warned_unstamped.add(part.name)
            self.rospy.logwarn(f"pose_republisher: {part.input_topic}: header stamp 0 (no stamp): accepted, "
                               f"counted in unstamped (warned once)")
        T = self.rep.on_pose(part.name, pose_to_matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w)), age,
                             lambda: self._lookup(frame, msg.header.stamp, self.tf_timeout), frame)
        if T is not None:
            self.outs[part.name].publish(self.to_pose(T))
        self.publish_status()
        self.publish_markers()

    def on_active(self, msg) -> None:
        self.rep.active_group = msg.data
        self.rep.sequence_outcome = ""
        self.publish_markers()

    def on_result(self, msg) -> None:
        try:
            outcome = str(json.loads(msg.data).get("outcome") or "ended")
        except (ValueError, AttributeError):
            outcome = "ended"
        self.rep.sequence_outcome = outcome[:40]
        self.publish_markers()

    def tick_outputs(self, _evt) -> None:
        try:
            for part, T in self.rep.outputs():
                self.outs[part.name].publish(self.to_pose(T))
            self.publish_status()
        except Exception as exc:  # noqa: BLE001 - never raise out of the timer
            if not ros_shutting_down():
                self.rospy.logerr_throttle(5.0, f"pose_republisher: {exc}")


def main() -> None:
    import rospy
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String
    from std_srvs.srv import Trigger, TriggerResponse

    from ..devices.peg_geometry import load_layout
    from ..devices.pose_republisher import PoseRepublisher

    rospy.init_node("pose_republisher")
    target = rospy.get_param("~target_frame", "base_link")
    rate_hz = float(rospy.get_param("~rate_hz", 10.0))
    markers_hz = float(rospy.get_param("~markers_rate_hz", 5.0))
    layout = load_layout(rospy.get_param("~layout", "") or None)
    parts = _parts(rospy, layout)
    rep = PoseRepublisher(parts, target, float(rospy.get_param("~max_age", 1.0)),
                          float(rospy.get_param("~max_jump", 0.05)),
                          float(rospy.get_param("~max_jump_angle", 0.35)),
                          int(rospy.get_param("~max_consecutive_faults", 25)),
                          float(rospy.get_param("~input_future_tolerance", 0.1)))
    node = _Node(rospy, rep, parts, target, rospy.get_param("~controller", "etasl_controller_cmd"),
                 float(rospy.get_param("~tf_timeout", 0.1)), bool(rospy.get_param("~truth_frames", True)))
    if rospy.get_param("~publish_camera_tf", True):
        main.static_broadcaster = _broadcast_camera(rospy, target, layout)  # keep alive

    def on_reset(_req) -> TriggerResponse:
        rep.reset()
        node.publish_status()
        return TriggerResponse(success=True, message="reset: last good poses and errors cleared")

    subs = [rospy.Subscriber(p.input_topic, PoseStamped, node.on_pose, callback_args=p, queue_size=10)
            for p in parts]
    subs.append(rospy.Subscriber("~active_group", String, node.on_active, queue_size=5))
    subs.append(rospy.Subscriber(rospy.get_param("~sequence_result_topic", "/peg_sequence/result"), String,
                                 node.on_result, queue_size=1))
    rospy.Service("~reset", Trigger, on_reset)
    node.publish_status()
    node.publish_markers()
    if rate_hz > 0:
        rospy.Timer(rospy.Duration(1.0 / rate_hz), node.tick_outputs)
    if markers_hz > 0:
        rospy.Timer(rospy.Duration(1.0 / markers_hz), lambda _evt: node.publish_markers())
    rospy.spin()
    del subs
