"""Pose republisher node: camera PoseStamped -> task input Pose, plus rviz markers.

:ROS Parameters:
    ``~controller`` (str, ``etasl_controller_cmd``): outputs go to ``/<controller>/<output>``.
    ``~target_frame`` (str, ``base_link``): frame of the published poses (tf2 transform).
    ``~camera_prefix`` (str, ``/camera/parts``): default inputs ``<prefix>/<part>``.
    ``~parts`` (list of dicts name/input/output/shape/size, optional): overrides the
        default peg_1..peg_5 -> peg1_frame..peg5_frame, bar -> block_frame.
    ``~max_age`` (float, s, 1.0): poses older than this on arrival are rejected.
    ``~max_jump`` (float, m, 0.05) / ``~max_jump_angle`` (float, rad, 0.35).
    ``~max_consecutive_faults`` (int, 25): persistent fault -> ``error: <reason>``.
    ``~rate_hz`` (float, 10): republish the last good poses and markers (0: on input only).
    ``~tf_timeout`` (float, s, 0.1).
    ``~layout`` (str, package ``config/peg_layout.yaml``): peg length, bar size, camera extrinsic.
    ``~publish_camera_tf`` (bool, true): broadcast the layout's camera extrinsic
        ``target_frame -> camera frame`` as a static transform.

:Topics:
    in: every part's PoseStamped; ``~active_group`` (std_msgs/String, remap it to the
    sequence's active-group topic). out: ``/<controller>/<output>`` (geometry_msgs/Pose,
    latched), ``~markers`` (visualization_msgs/MarkerArray), ``~status`` (std_msgs/String JSON).

:Services:
    ``~reset`` (std_srvs/Trigger): explicit restart (clears the error and last good poses).
"""
from __future__ import annotations

import json
import threading

import numpy as np


def main() -> None:
    import rospy
    import tf2_ros
    from geometry_msgs.msg import Pose, PoseStamped, TransformStamped
    from std_msgs.msg import ColorRGBA, String
    from std_srvs.srv import Trigger, TriggerResponse
    from visualization_msgs.msg import Marker, MarkerArray

    from ..devices.peg_geometry import load_layout
    from ..devices.pose_republisher import (PartSpec, PoseFilter, default_parts, matrix_to_quat,
                                            pose_to_matrix)

    rospy.init_node("pose_republisher")
    controller = rospy.get_param("~controller", "etasl_controller_cmd")
    target = rospy.get_param("~target_frame", "base_link")
    rate_hz = float(rospy.get_param("~rate_hz", 10.0))
    tf_timeout = rospy.Duration(float(rospy.get_param("~tf_timeout", 0.1)))
    layout = load_layout(rospy.get_param("~layout", "") or None)
    raw_parts = rospy.get_param("~parts", None)
    if raw_parts:
        parts = [PartSpec(p["name"], p["input"], p["output"], p.get("shape", "cylinder"),
                          tuple(p.get("size", (0.02, layout.peg_length)))) for p in raw_parts]
    else:
        parts = default_parts(layout.n_holes, rospy.get_param("~camera_prefix", "/camera/parts"),
                              layout.peg_length, layout.bar_size)
    filters = {p.name: PoseFilter(float(rospy.get_param("~max_age", 1.0)),
                                  float(rospy.get_param("~max_jump", 0.05)),
                                  float(rospy.get_param("~max_jump_angle", 0.35)),
                                  int(rospy.get_param("~max_consecutive_faults", 25))) for p in parts}
    lock = threading.Lock()
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    if rospy.get_param("~publish_camera_tf", True):
        st = tf2_ros.StaticTransformBroadcaster()
        T = layout.camera.T_base_camera
        msg = TransformStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id, msg.child_frame_id = target, layout.camera.frame
        msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = T[:3, 3]
        (msg.transform.rotation.x, msg.transform.rotation.y, msg.transform.rotation.z,
         msg.transform.rotation.w) = matrix_to_quat(T[:3, :3])
        st.sendTransform(msg)
        main.static_broadcaster = st  # keep alive

    outs = {p.name: rospy.Publisher(f"/{controller}/{p.output}", Pose, queue_size=1, latch=True) for p in parts}
    pub_markers = rospy.Publisher("~markers", MarkerArray, queue_size=1, latch=True)
    pub_status = rospy.Publisher("~status", String, queue_size=1, latch=True)
    active = {"group": ""}

    def transform_of(frame: str, stamp):
        """T_target_frame (4x4) from tf2; None if unavailable."""
        if frame == target:
            return np.eye(4)
        try:
            tr = buffer.lookup_transform(target, frame, stamp, tf_timeout)
        except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
            try:   # a scan stamped before the static extrinsic arrived: use the latest
                tr = buffer.lookup_transform(target, frame, rospy.Time(0), tf_timeout)
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                return None
        t, q = tr.transform.translation, tr.transform.rotation
        return pose_to_matrix((t.x, t.y, t.z), (q.x, q.y, q.z, q.w))

    def publish_status() -> None:
        errors = [f"{n}: {f.error}" for n, f in filters.items() if f.error]
        status = f"error: {'; '.join(errors)}" if errors else "ok"
        pub_status.publish(String(json.dumps({"status": status, "parts": {n: f.counts() for n, f in filters.items()}})))

    def publish_outputs() -> None:
        for p in parts:
            f = filters[p.name]
            if f.error is None and f.last_good is not None:
                outs[p.name].publish(to_pose(f.last_good))

    def to_pose(T) -> Pose:
        m = Pose()
        m.position.x, m.position.y, m.position.z = (float(v) for v in T[:3, 3])
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = matrix_to_quat(T[:3, :3])
        return m

    def markers() -> MarkerArray:
        arr = MarkerArray()
        now = rospy.Time.now()
        for i, p in enumerate(parts):
            f = filters[p.name]
            m = Marker()
            m.header.frame_id, m.header.stamp = target, now
            m.ns, m.id = "parts", i
            if f.last_good is None:
                m.action = Marker.DELETE
                arr.markers.append(m)
                continue
            T = f.last_good.copy()
            if p.shape == "box":
                m.type = Marker.CUBE
                m.scale.x, m.scale.y, m.scale.z = p.size
                T[:3, 3] = T[:3, 3] + T[:3, :3] @ np.array([p.size[0] / 2, 0.0, -p.size[2] / 2])
                m.color = ColorRGBA(0.45, 0.5, 0.6, 0.5)
            else:
                m.type = Marker.CYLINDER
                m.scale.x = m.scale.y = p.size[0]
                m.scale.z = p.size[1]
                T[:3, 3] = T[:3, 3] - T[:3, 2] * (p.size[1] / 2)    # tip frame -> centre
                m.color = ColorRGBA(0.1, 0.6, 1.0, 1.0) if f.error is None else ColorRGBA(1.0, 0.0, 0.0, 1.0)
            m.pose = to_pose(T)
            arr.markers.append(m)
        t = Marker()
        t.header.frame_id, t.header.stamp = target, now
        t.ns, t.id, t.type = "active_group", 0, Marker.TEXT_VIEW_FACING
        t.pose.position.x, t.pose.position.y, t.pose.position.z = 0.55, 0.0, 0.45
        t.pose.orientation.w = 1.0
        t.scale.z = 0.04
        t.color = ColorRGBA(1.0, 1.0, 1.0, 1.0)
        t.text = f"active: {active['group'] or '-'}"
        arr.markers.append(t)
        return arr

    def on_pose(msg: PoseStamped, part: PartSpec) -> None:
        with lock:
            f = filters[part.name]
            if f.error is not None:
                return
            p, q = msg.pose.position, msg.pose.orientation
            T_frame_part = pose_to_matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
            if T_frame_part is None:
                f.offer(None, 0.0)
            else:
                age = 0.0 if msg.header.stamp.is_zero() else (rospy.Time.now() - msg.header.stamp).to_sec()
                T_target_frame = transform_of(msg.header.frame_id or target, msg.header.stamp)
                if T_target_frame is None:
                    f.reject("tf", f"no transform {msg.header.frame_id} -> {target}")
                elif f.offer(T_target_frame @ T_frame_part, age):
                    outs[part.name].publish(to_pose(f.last_good))
            publish_status()
            pub_markers.publish(markers())

    def on_active(msg: String) -> None:
        active["group"] = msg.data

    def on_reset(_req) -> TriggerResponse:
        with lock:
            for f in filters.values():
                f.reset()
            publish_status()
        return TriggerResponse(success=True, message="reset: last good poses and errors cleared")

    subs = [rospy.Subscriber(p.input_topic, PoseStamped, on_pose, callback_args=p, queue_size=10) for p in parts]
    subs.append(rospy.Subscriber("~active_group", String, on_active, queue_size=1))
    rospy.Service("~reset", Trigger, on_reset)
    with lock:
        publish_status()

    if rate_hz > 0:
        def tick(_evt) -> None:
            try:
                with lock:
                    publish_outputs()
                    pub_markers.publish(markers())
                    publish_status()
            except Exception as exc:  # never raise out of the loop
                rospy.logerr_throttle(5.0, f"pose_republisher: {exc}")
        rospy.Timer(rospy.Duration(1.0 / rate_hz), tick)
    rospy.spin()
    del subs
