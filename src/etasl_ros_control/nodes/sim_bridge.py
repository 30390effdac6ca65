"""sim_bridge node: glue between the scene simulator and the device simulators (``sim:=true``).

* ``/scene_simulator/contact_wrench`` (WrenchStamped, ft_frame) -> ``/netft_simulator/wrench``
  (geometry_msgs/Wrench, what the NetF/T simulator streams; the types differ, so a remap
  alone connects nothing).
* ``/robotiq_2f_simulator/object_position`` (Float64, counts): the finger position at which a
  peg between the fingers is touched (NaN: no peg), from the robot's ``peg_tip`` pose
  (forward kinematics of ``/joint_states``) and the scene's peg positions
  (``/scene_simulator/state``), with the layout's grasp tolerances.

:ROS Parameters:
    ``~layout`` (str, package default), ``~urdf`` (str, package ``urdf/kr6r900sixx.urdf``),
    ``~stroke_mm`` (float, 85: 2F-85 opening at count 0), ``~rate_hz`` (float, 50),
    ``~joint_states_topic`` (str, ``/joint_states``: the robot's joint positions).
"""
from __future__ import annotations

import json
import math
import threading

from ..devices.robotiq_sim import object_between_fingers
from ..launching import publish_unless_shut_down


def main() -> None:
    import rospy
    from geometry_msgs.msg import Wrench, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String

    from ..devices.peg_geometry import load_layout
    from ..devices.scene_sim import ARM_JOINTS, ToolKinematics

    rospy.init_node("sim_bridge")
    layout = load_layout(rospy.get_param("~layout", "") or None)
    kin = ToolKinematics(rospy.get_param("~urdf", "") or None)
    stroke = float(rospy.get_param("~stroke_mm", 85.0))
    g = layout.grasp
    w_pub = rospy.Publisher("/netft_simulator/wrench", Wrench, queue_size=5)
    o_pub = rospy.Publisher("/robotiq_2f_simulator/object_position", Float64, queue_size=1, latch=True)
    lock = threading.Lock()
    st = {"q": None, "pegs": {}}

    def on_wrench(m):
        publish_unless_shut_down(w_pub, m.wrench)

    def on_js(m):
        try:
            q = [m.position[m.name.index(j)] for j in ARM_JOINTS]
        except ValueError:
            return
        with lock:
            st["q"] = q

    def on_scene(m):
        try:
            d = json.loads(m.data)
        except ValueError:
            return
        with lock:
            st["pegs"] = d.get("pegs", {}) or {}

    rospy.Subscriber("/scene_simulator/contact_wrench", WrenchStamped, on_wrench, queue_size=5)
    rospy.Subscriber(rospy.get_param("~joint_states_topic", "/joint_states"), JointState, on_js, queue_size=5)
    rospy.Subscriber("/scene_simulator/state", String, on_scene, queue_size=2)
    rate = rospy.Rate(float(rospy.get_param("~rate_hz", 50.0)))
    last = None
    while not rospy.is_shutdown():
        with lock:
            q, pegs = st["q"], dict(st["pegs"])
        val = math.nan
        if q is not None:
            val = object_between_fingers(pegs, kin.fk(q, ("peg_tip",))[0], g.lateral_tolerance,
                                         g.axial_tolerance, stroke)
        if last is None or not (val == last or (math.isnan(val) and math.isnan(last))):
            if not publish_unless_shut_down(o_pub, Float64(val)):
                break
            last = val
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
