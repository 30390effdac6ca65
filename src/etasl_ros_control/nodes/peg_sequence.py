"""peg_sequence node: runs the peg-in-hole SMACH machine once and publishes its result.

:ROS Parameters:
    ``~controller`` (str, ``etasl_controller_cmd``), ``~n_pegs`` (int, 5),
    ``~scan_source`` (str, ``service``): where part poses come from: ``service`` (``~scan_service``
    makes the camera publish one scan per call), ``camera`` (a window of ``n_scans`` poses of the
    camera pipeline's stream on ``<camera_prefix>/<part>``, no service) or ``fixed`` (the part
    poses of ``~layout``, default config/peg_layout.yaml; thesis 6.8),
    ``~scan_service`` (str, ``/scene_simulator/scan``), ``~n_scans`` (int, 8),
    ``~scan_timeout`` (float, s wall, 3): camera connections, scan service and poses,
    ``~camera_prefix`` (str, ``/camera/parts``), ``~averaged_prefix`` (str, ``/camera/averaged``),
    ``~bias_service`` (str, ''), ``~stop_service`` (str, ''),
    ``~stage_timeout`` (float, s ROS time, 20), ``~gripper_timeout`` (float, s, 5),
    ``~max_retries`` (int, 1), ``~start_delay`` (float, s ROS time, 0.5): wait before starting,
    ``~wait_timeout`` (float, s wall, 60): how long to wait for the controller's activate_cmd and
    for a gripper status without communication fault (``Robotiq2FGripperRobotInput``),
    ``~exit_on_done`` (bool, false): shut the node down after the result.
    ``~hardware_state_topic`` (str, ``/etasl_control_node/hardware_state``; '' = no wait) and
    ``~hardware_timeout`` (float, s wall, 30): the first state, ``WAIT_HARDWARE``, waits that long
    for the robot (first valid RSI datagram) and the controller running; else the run aborts with
    e.g. ``robot not connected: no RSI datagram on 0.0.0.0:49152 from 192.168.1.20:* for 30 s`` before anything moves.

:Topics:
    out: ``~state`` (std_msgs/String, latched): active state, on every transition;
    ``~structure`` (String JSON, latched): the machine's states and transitions
    (:func:`..sequence.graph.machine_structure`; ``rosrun etasl_ros_control smach_graph`` draws it);
    ``~progress`` (String JSON, one per placed peg); ``~result`` (String JSON, latched):
    ``{outcome, reason, pegs: [{peg, retries, time_s, state}], makespan_s, input_faults}`` (``makespan_s``
    null when the run aborts before it starts: controller or gripper driver not there);
    ``input_faults``: one ``{state, part, scans, nonfinite, outliers, used}`` per scan request
    that rejected camera poses (NaN, or outliers > 5 mm / 0.05 rad from the median;
    fewer than a majority usable for the peg being picked or the bar aborts the run).

:Services:
    ``~stop`` (std_srvs/Trigger): abort the running sequence (robot held, reason "stop requested").
"""
from __future__ import annotations

import json
import threading


def main() -> None:
    import rospy
    from std_msgs.msg import String
    from std_srvs.srv import Trigger, TriggerResponse

    from ..sequence.peg import PegProgress, PegSequenceConfig, build_peg_machine
    from ..exceptions import EtaslError
    from ..sequence.states import EventListener, StopFlag

    rospy.init_node("peg_sequence")
    import smach
    smach.set_loggers(rospy.loginfo, rospy.logwarn, lambda *a: None, rospy.logerr)  # no per-state debug spam
    cfg = PegSequenceConfig(
        controller=rospy.get_param("~controller", "etasl_controller_cmd"),
        n_pegs=int(rospy.get_param("~n_pegs", 5)),
        scan_source=rospy.get_param("~scan_source", "service"),
        scan_service=rospy.get_param("~scan_service", "/scene_simulator/scan"),
        layout_file=rospy.get_param("~layout", ""),
        n_scans=int(rospy.get_param("~n_scans", 8)),
        scan_timeout_s=float(rospy.get_param("~scan_timeout", 3.0)),
        camera_prefix=rospy.get_param("~camera_prefix", "/camera/parts"),
        averaged_prefix=rospy.get_param("~averaged_prefix", "/camera/averaged"),
        bias_service=rospy.get_param("~bias_service", ""),
        stop_service=rospy.get_param("~stop_service", ""),
        stage_timeout_s=float(rospy.get_param("~stage_timeout", 20.0)),
        gripper_timeout_s=float(rospy.get_param("~gripper_timeout", 5.0)),
        max_retries=int(rospy.get_param("~max_retries", 1)),
        hardware_state_topic=str(rospy.get_param("~hardware_state_topic", "/etasl_control_node/hardware_state")),
        hardware_timeout_s=float(rospy.get_param("~hardware_timeout", 30.0)))
    state_pub = rospy.Publisher("~state", String, queue_size=10, latch=True)
    progress_pub = rospy.Publisher("~progress", String, queue_size=10)
    result_pub = rospy.Publisher("~result", String, queue_size=1, latch=True)
    stop = StopFlag()

    def on_stop(_req):
        stop.set("stop requested")
        return TriggerResponse(success=True, message="stop requested")
    rospy.Service("~stop", Trigger, on_stop)

    listener = EventListener(f"/{cfg.controller}/e_event")
    def on_progress(s: str) -> None:
        progress_pub.publish(String(s))
        p = json.loads(s)["progress"]
        rospy.loginfo("peg %d placed in %.2f s (retries %d)", p["peg"], p.get("time_s", 0.0), p["retries"])
    progress = PegProgress(cfg.n_pegs, on_progress)
    try:
        sm = build_peg_machine(cfg, listener, stop, progress, rospy.get_time)
    except (ValueError, EtaslError) as e:
        rospy.logfatal(f"peg_sequence: {e}")
        raise SystemExit(2) from None

    from ..sequence.graph import machine_structure
    rospy.Publisher("~structure", String, queue_size=1, latch=True).publish(
        String(json.dumps(machine_structure(sm, rospy.get_name().strip("/")))))

    def on_transition(ud, states):
        state_pub.publish(String(" ".join(sm.get_active_states())))
    sm.register_transition_cb(on_transition)
    sm.register_start_cb(on_transition)
    state_pub.publish(String("WAITING"))

    def abort_before_start(reason: str) -> None:
        # nothing ran, so nothing was timed: the makespan is null (never 0), the reason says why
        result_pub.publish(String(json.dumps({"outcome": "aborted", "reason": reason, "pegs": progress.as_list(),
                                              "makespan_s": None, "input_faults": []})))
    try:
        rospy.wait_for_service(f"/{cfg.controller}/activate_cmd", timeout=float(rospy.get_param("~wait_timeout", 60.0)))
    except rospy.ROSException:
        abort_before_start("controller not available")
        rospy.logerr("peg_sequence: controller %s not available", cfg.controller)
        rospy.spin()
        return
    # the gripper driver too: at start-up it may still be connecting (gFLT 0x09, no communication)
    from ..msg import Robotiq2FGripper_robot_input
    ready = threading.Event()

    def on_gripper(m) -> None:
        if m.gFLT != 0x09:
            ready.set()
    sub = rospy.Subscriber("Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, on_gripper, queue_size=1)
    import time as _wall
    w_end = _wall.monotonic() + float(rospy.get_param("~wait_timeout", 60.0))
    while not ready.wait(0.05) and not rospy.is_shutdown() and _wall.monotonic() < w_end:
        pass
    if not ready.is_set():
        abort_before_start("gripper driver not communicating")
        rospy.logerr("peg_sequence: no status from the gripper driver without a communication fault")
        rospy.spin()
        return
    sub.unregister()
    delay = float(rospy.get_param("~start_delay", 0.5))
    t_wait = rospy.get_time() + delay
    while not rospy.is_shutdown() and rospy.get_time() < t_wait:
        rospy.sleep(0.01)
    t0 = rospy.get_time()
    result: dict = {}

    def run():
        try:
            outcome = sm.execute()
        except Exception as e:  # the machine must never take the node down
            outcome, sm.userdata.reason = "aborted", f"{type(e).__name__}: {e}"
        reason = sm.userdata.reason if outcome != "succeeded" else ""
        result.update(outcome=outcome, reason=reason, pegs=progress.as_list(), makespan_s=rospy.get_time() - t0,
                      input_faults=progress.faults())
        state_pub.publish(String(outcome.upper()))
        result_pub.publish(String(json.dumps(result)))
        (rospy.loginfo if outcome == "succeeded" else rospy.logerr)("peg_sequence: %s %s", outcome, reason)
        if rospy.get_param("~exit_on_done", False):
            rospy.signal_shutdown("sequence done")

    th = threading.Thread(target=run, daemon=True)
    th.start()
    rospy.on_shutdown(lambda: (sm.request_preempt(), th.join(2.0)))
    rospy.spin()
