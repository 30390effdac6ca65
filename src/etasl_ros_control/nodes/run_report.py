"""run_report node: records a peg run and writes ``<report_dir>/<time>/report.json`` + plots.

Records ``/joint_states`` (arm joints), ``/<controller>/e_event``,
``/<controller>/active_groups``, ``/<controller>/ee_frame``, the wrench topic,
the scene state and the sequence's state/progress/result. When the sequence
publishes its result it asks the control node for its loop report (compute
times, saturation events, RSI counters) and writes the report (see
:mod:`etasl_ros_control.report`) and prints the per-peg table (inserted, time, lateral/depth error,
max force, retries, the scene's state). The outcome is cross-checked against the scene's per-peg
judgement: a ``succeeded`` with fewer pegs inserted than asked is written as ``aborted`` with the
reason (rosout ERROR); ``sequence_outcome`` keeps what the sequence said, ``pegs_asked`` and
``judge`` say what was asked and who judged.

:ROS Parameters:
    ``~controller`` (str, ``etasl_controller_cmd``), ``~report_dir`` (str, package ``results/``),
    ``~latest`` (str, ''): also copy the run to ``<report_dir>/<latest>`` (``make sim``: ``sim-latest``),
    ``~harness`` (str, ``rsi_sim``): what drives the robot, ``rsi_sim`` (the KUKA RSI driver against
    the RSI simulator), ``rsi_robot`` (against a real KR C4) or ``integrator`` (simulated axes in the
    control node); it decides which figures apply (:mod:`etasl_ros_control.report.figures`),
    ``~wrench_topic`` (str, ``/netft_data``, WrenchStamped), ``~scene_state`` (str,
    ``/scene_simulator/state``), ``~sequence`` (str, ``/peg_sequence``),
    ``~control_report`` (str, ``/etasl_control_node/report``), ``~control_node`` (str,
    ``/etasl_control_node``: its process and children's real-time policies are read back),
    ``~joint_limits_file`` (str, package ``config/joint_limits.yaml``), ``~limit_tolerance`` (float,
    0.02: relative slack of the host's velocity/acceleration check), ``~period`` (float, s, 0.004:
    the robot cycle the sample pairs are counted in, :mod:`etasl_ros_control.report.host_limits`),
    ``~exit_on_done`` (bool, false), ``~bag`` (str, '': the launch's rosbag, named in the report's ``bag``),
    ``~injected_topic`` (str, ``/fault_injector/injected``: the fault injector's latched JSON list),
    ``~pose_status`` (str, ``/pose_republisher/status``), ``~netft_stats`` (str, ``/netft_driver/stats``:
    the F/T driver's counters, copied to ``netft_counters``), ``~rsi_simulator_stats`` (str,
    ``/kuka_rsi_simulator/stats``: the robot's counters, ``rsi_sim`` only), ``~final_window`` (float, s,
    0.2: ROS time before the last joint sample over which ``final_joint_speed_max`` is taken),
    ``~settle_timeout`` (float, s wall, 3.0: after an abort, wait this long at most for the robot to
    stand still, ``|qdot| <= ~stopped_speed`` (float, rad/s, 1e-3), before writing).

The headline figures and ``unmeasured`` / ``not_applicable`` / ``sources``: see
:mod:`etasl_ros_control.report` (a figure whose source did not answer is null with the reason,
and such a report fails validation). The lower bound: :mod:`etasl_ros_control.sequence.lower_bound`
(``lb_assumptions``, ``lb_gripper_strokes``).

Fault keys added to the report (besides the :mod:`etasl_ros_control.report` keys):
``final_joint_speed_max`` [rad/s] (max ``|qdot|`` over the last ``final_window`` of ``/joint_states``),
``robot_stopped`` (bool, ``final_joint_speed_max <= stopped_speed``; both null, unmeasured with the reason, when
``/joint_states`` ended more than 0.5 s before the report: a lost robot), ``faults_injected`` (what the
fault injector did), ``input_faults`` (the sequence's rejected scan poses), ``camera_faults`` (the
scene simulator's applied camera faults), ``missing_pegs``, ``pose_republisher`` (its status and
per-part rejection counts), ``rsi_counters`` (the RSI driver's counters, null without RSI),
``rsi_robot_counters`` (the RSI simulator's counters, null without it), ``rsi_late_events``
(``[t_s, kind, latency_ms(, command_ms, state_ms, frozen_ms)]`` of the host's last late/missed RSI
replies, t from the first motion; from the I/O child also when the controller's command reached it
(null: never, it braked), when the state for the controller left it, ms after the datagram, and the
longest time the child itself did not run while it waited).
"""
from __future__ import annotations

import json
import time

from ..kr6 import KR6_JOINTS, KR6_LIMITS_FILE
from ..paths import package_path

JOINTS = list(KR6_JOINTS)


def node_policies(node: str) -> tuple[dict, str]:
    """``rt_policies`` of ROS node ``node``'s process and its children, read back from /proc (same host)."""
    import xmlrpc.client

    import rosgraph
    import rospy

    from ..hardware.rt_audit import process_tree_policies
    try:
        uri = rosgraph.Master(rospy.get_name()).lookupNode(node)
        code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
        if code != 1:
            return {}, f"{node}: getPid failed ({msg})"
    except Exception as e:  # noqa: BLE001 - any failure is a reason, not a crash
        return {}, f"{node}: {type(e).__name__}: {e}"
    pol = process_tree_policies(int(pid), node.strip("/"))
    return pol, "" if pol else f"{node}: pid {pid} not readable here (another host?)"


def fetch(service: str, timeout: float) -> tuple[dict | None, str]:
    """A std_srvs/Trigger service's JSON-object answer, or None and why not."""
    import rospy
    from std_srvs.srv import Trigger
    try:
        rospy.wait_for_service(service, timeout=timeout)
        r = rospy.ServiceProxy(service, Trigger)()
    except (rospy.ROSException, rospy.ServiceException) as e:
        return None, f"{service}: {e}"
    if not r.success:
        return None, f"{service}: {r.message}"
    try:
        d = json.loads(r.message)
    except ValueError as e:
        return None, f"{service}: unreadable answer ({e})"
    return (d, "") if isinstance(d, dict) else (None, f"{service}: not a JSON object")


def _subscribe(rec, ctrl: str, seq: str) -> list:
    """The recorder's subscribers (kept alive by the caller)."""
    import rospy
    from geometry_msgs.msg import Pose, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    def stamp(m) -> float:
        s = m.header.stamp.to_sec()
        return s if s > 0 else rospy.get_time()

    def on_wrench(m):
        f, tq = m.wrench.force, m.wrench.torque
        rec.on_wrench(stamp(m), [f.x, f.y, f.z, tq.x, tq.y, tq.z])

    now = rospy.get_time
    # the placed pegs are on the console once, from the sequence (its ~progress is not printed here)
    return [
        rospy.Subscriber("/joint_states", JointState,
                         lambda m: rec.on_joint_state(stamp(m), m.name, m.position, m.velocity), queue_size=500),
        rospy.Subscriber(f"/{ctrl}/active_groups", String, lambda m: rec.on_active_groups(now(), m.data),
                         queue_size=50),
        rospy.Subscriber(f"/{ctrl}/e_event", String, lambda m: rec.on_event(now(), m.data), queue_size=100),
        rospy.Subscriber(f"/{ctrl}/ee_frame", Pose,
                         lambda m: rec.on_ee_position(now(), [m.position.x, m.position.y, m.position.z]),
                         queue_size=500),
        rospy.Subscriber(rospy.get_param("~wrench_topic", "/netft_data"), WrenchStamped, on_wrench, queue_size=500),
        rospy.Subscriber(rospy.get_param("~scene_state", "/scene_simulator/state"), String,
                         lambda m: rec.on_scene_state(m.data), queue_size=5),
        rospy.Subscriber(f"{seq}/state", String, lambda m: rec.on_sequence_state(now(), m.data), queue_size=50),
        rospy.Subscriber(f"{seq}/result", String, lambda m: rec.on_result(m.data), queue_size=1),
        rospy.Subscriber(rospy.get_param("~injected_topic", "/fault_injector/injected"), String,
                         lambda m: rec.on_injected(m.data), queue_size=5),
        rospy.Subscriber(rospy.get_param("~pose_status", "/pose_republisher/status"), String,
                         lambda m: rec.on_pose_status(m.data), queue_size=5)]


def _writer(rec, harness: str, report_dir: str, latest: str):
    """``write(outcome_default)``: fetch the counters, build, write, print; once."""
    import threading

    import rospy

    from ..report import validate_report, write_report
    from ..sequence.run_recorder import peg_table, summary_line
    written = {"path": ""}
    write_lock = threading.Lock()

    def write(outcome_default: str = "incomplete") -> None:
        with write_lock:
            if written["path"]:
                return
            ctl, ctl_err = fetch(rospy.get_param("~control_report", "/etasl_control_node/report"), 1.0)
            robot, robot_err = None, "no RSI simulator in this harness"
            if harness == "rsi_sim":
                robot, robot_err = fetch(rospy.get_param("~rsi_simulator_stats", "/kuka_rsi_simulator/stats"), 1.0)
            pol, pol_err = node_policies(rospy.get_param("~control_node", "/etasl_control_node"))
            if pol_err:
                rospy.logwarn(f"run_report: real-time policies not read back: {pol_err}")
            netft, netft_err = fetch(rospy.get_param("~netft_stats", "/netft_driver/stats"), 1.0)
            rep, samples = rec.build(ctl, ctl_err, robot, robot_err, pol, outcome_default, t_end=rospy.get_time(),
                                     netft_counters=netft, netft_counters_error=netft_err or None)
            rep["bag"] = str(rospy.get_param("~bag", "")) or None      # the run's rosbag (record:=true)
            if rep.get("sequence_outcome") == "succeeded" and rep.get("outcome") != "succeeded":
                rospy.logerr(f"run_report: {rep.get('reason')}")
            written["path"] = path = write_report(rep, report_dir, samples, latest=latest or None)
            print("\n".join(peg_table(rep)), flush=True)
            print(f"run report: {path}", flush=True)
            problems = validate_report(rep)
            if problems and rep.get("sequence_outcome") in (None, "preempted"):
                # an interrupted run (Ctrl-C, a stop): figures of nodes already gone are unmeasured, as said
                rospy.logwarn("run_report: interrupted run, the report is incomplete: " + "; ".join(problems))
            elif problems:
                rospy.logerr("run_report: the report is not valid: " + "; ".join(problems))
            print(json.dumps(summary_line(rep)), flush=True)
    return write


def main() -> None:
    import rospy

    from ..limits import JointLimitsArrays, load_joint_limits
    from ..report import HARNESSES
    from ..sequence.peg import PegSequenceConfig
    from ..sequence.run_recorder import RecorderConfig, RunRecorder

    rospy.init_node("run_report")
    harness = str(rospy.get_param("~harness", "rsi_sim"))
    if harness not in HARNESSES:
        rospy.logfatal(f"run_report: ~harness must be one of {HARNESSES}, got {harness!r}")
        raise SystemExit(2)
    ctrl = rospy.get_param("~controller", "etasl_controller_cmd")
    seq = rospy.get_param("~sequence", "/peg_sequence")
    report_dir = rospy.get_param("~report_dir", "") or package_path("results")
    lim_file = rospy.get_param("~joint_limits_file", "") or KR6_LIMITS_FILE
    settle_timeout = float(rospy.get_param("~settle_timeout", 3.0))
    rec = RunRecorder(RecorderConfig(
        joints=JOINTS, limits=JointLimitsArrays.from_limits(load_joint_limits(JOINTS, lim_file)), harness=harness,
        limit_tolerance=float(rospy.get_param("~limit_tolerance", 0.02)),
        period_s=float(rospy.get_param("~period", 0.004)),
        final_window_s=float(rospy.get_param("~final_window", 0.2)),
        stopped_speed=float(rospy.get_param("~stopped_speed", 1e-3)),
        gripper_speed=PegSequenceConfig().gripper_speed))
    subs = _subscribe(rec, ctrl, seq)  # noqa: F841 - kept alive for the node's life
    write = _writer(rec, harness, report_dir, rospy.get_param("~latest", ""))
    rospy.on_shutdown(lambda: write("incomplete"))
    while not rospy.is_shutdown() and not rec.done.wait(0.1):
        pass
    if rec.done.is_set():
        try:
            rospy.sleep(0.3)
        except rospy.ROSInterruptException:     # Ctrl-C right after the end: the shutdown hook writes
            return
        if rec.result.get("outcome") != "succeeded":
            # an aborted run brakes: wait (wall time) until the robot stands still, then write
            w_end = time.monotonic() + settle_timeout
            while not rospy.is_shutdown() and time.monotonic() < w_end and not rec.stopped():
                time.sleep(0.05)
        write()
        if rospy.get_param("~exit_on_done", False):
            from .launch_check import end_launch
            end_launch("run_report: report written, ending the launch (exit_on_done)")
            rospy.signal_shutdown("report written")
    rospy.spin()
