"""``cad_to_task sequence``: the SMACH machine of a generated task on the ROS stack (the ROS adapter of
:mod:`..cad.runs.ros_sequence`, where the machine is built; parameters and topics are documented there)."""
from __future__ import annotations

import json
import runpy
import threading

__all__ = ["main"]


def _machine(rospy, g: dict, controller: str, done_steps: list):
    """The CAD machine of the task's SEQUENCE (:func:`..cad.runs.ros_sequence.build_cad_machine`) and its stop flag."""
    from ..cad.runs.ros_sequence import build_cad_machine, make_scan_and_wait
    from ..sequence.states import EventListener, GripperCommand, StopFlag
    steps = list(g["SEQUENCE"])
    parts = rospy.get_param("~parts", [f"peg_{i}" for i in range(1, 6)] + ["bar"])
    parts = [g["BASE"], *g["PARTS"]] if parts == "auto" else list(parts)
    scan_service = rospy.get_param("~scan_service", "/scene_simulator/scan")
    n_scans = int(rospy.get_param("~n_scans", 8))
    cam, avg = rospy.get_param("~camera_prefix", "/camera/parts"), rospy.get_param("~averaged_prefix",
                                                                                    "/camera/averaged")
    g_timeout = float(rospy.get_param("~gripper_timeout", 5.0))
    ScanAndWait = make_scan_and_wait()
    stop = StopFlag()
    listener = EventListener(f"/{controller}/e_event")
    return build_cad_machine(
        steps, controller, listener, stop,
        lambda part: ScanAndWait(controller, [part + "_frame", g["BASE"] + "_frame"], service=scan_service,
                                 parts=parts, n_scans=n_scans, camera_prefix=cam, out_prefix=avg, stop=stop),
        lambda pos, obj: GripperCommand(pos, expect_object=obj, timeout_s=g_timeout, stop=stop),
        float(rospy.get_param("~stage_timeout", 20.0)), done_steps.append,
        float(rospy.get_param("~settle", 0.3)))


def _result(rospy, sm, outcome: str, t0: float, done_steps: list) -> dict:
    from std_msgs.msg import String
    res = {"outcome": outcome, "reason": sm.userdata.reason if outcome != "succeeded" else "",
           "makespan_s": rospy.get_time() - t0, "steps": list(done_steps)}
    topic = rospy.get_param("~scene_state_topic", "/scene_simulator/state")
    if topic:
        try:
            res["scene"] = json.loads(rospy.wait_for_message(topic, String, timeout=3.0).data)
        except (rospy.ROSException, ValueError) as e:
            res["scene"] = {"error": str(e)}
    return res


def main(argv=()) -> None:
    import rospy
    import smach
    from std_msgs.msg import String

    from ..jsonfile import write_json
    rospy.init_node("cad_sequence")
    smach.set_loggers(rospy.loginfo, rospy.logwarn, lambda *a: None, rospy.logerr)
    controller = rospy.get_param("~controller", "etasl_controller_cmd")
    g = runpy.run_path(rospy.get_param("~task_file"), init_globals={"mode": "robot"})
    state_pub = rospy.Publisher("~state", String, queue_size=10, latch=True)
    result_pub = rospy.Publisher("~result", String, queue_size=1, latch=True)
    done_steps: list[str] = []
    sm = _machine(rospy, g, controller, done_steps)
    sm.register_transition_cb(lambda ud, st: state_pub.publish(String(" ".join(sm.get_active_states()))))
    state_pub.publish(String("WAITING"))
    try:
        rospy.wait_for_service(f"/{controller}/activate_cmd", timeout=float(rospy.get_param("~wait_timeout", 60.0)))
    except rospy.ROSException:
        result_pub.publish(String(json.dumps({"outcome": "aborted", "reason": "controller not available"})))
        rospy.spin()
        return
    t_wait = rospy.get_time() + float(rospy.get_param("~start_delay", 0.5))
    while not rospy.is_shutdown() and rospy.get_time() < t_wait:
        rospy.sleep(0.01)
    t0 = rospy.get_time()

    def run() -> None:
        try:
            outcome = sm.execute()
        except Exception as e:  # the machine must never take the node down
            outcome, sm.userdata.reason = "aborted", f"{type(e).__name__}: {e}"
        res = _result(rospy, sm, outcome, t0, done_steps)
        path = rospy.get_param("~result_file", "")
        if path:
            write_json(path, res)
        state_pub.publish(String(outcome.upper()))
        result_pub.publish(String(json.dumps(res)))
        (rospy.loginfo if outcome == "succeeded" else rospy.logerr)("cad_sequence: %s %s", outcome, res["reason"])
        if rospy.get_param("~exit_on_done", False):
            rospy.signal_shutdown("sequence done")

    th = threading.Thread(target=run, daemon=True)
    th.start()

    def on_shutdown() -> None:
        sm.request_preempt()
        if threading.current_thread() is not th:
            th.join(2.0)
    rospy.on_shutdown(on_shutdown)
    rospy.spin()
