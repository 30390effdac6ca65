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
    Groups an earlier run left on (the controller's latched ``active_groups``, e.g. ``hold``) are switched
    off before the run (``-global.*``, as on a fresh controller): the node may be run again on the same
    control node (``bench/soak.py``).
    ``~compile_timeout`` (float, s wall, 600): while the control node says ``compiling task ...``
    (its ``~compiling`` parameter, under ``~control_node`` (str, ``/etasl_control_node``), or its rosout
    line; a first start compiles the task, later ones load it from the cache) the wait for the
    controller is extended to this.
    ``~scene_state_topic`` (str, ''; ``smach_peg.launch`` sets ``/scene_simulator/state`` with simulated
    devices; '' = no judge, a real cell): the world's judge. Every grasp (``JUDGE_GRASP_i``) and insertion (``JUDGE_INSERT_i``) must show in its
    per-peg state within ``~judge_timeout`` (float, s wall, 3); a scene whose status is
    ``error: ...`` or that publishes nothing for ``~scene_max_age`` (float, s wall and ROS time, 3)
    aborts the run at once: ``scene simulator stopped: ...`` (rosout ERROR, result, report).
    ``~max_bad_share`` (float, 0.1): braking RSI replies or missed cycles above this share of the
    cycles in the last ``~health_window`` (float, s, 10) of the control node's ``/diagnostics``
    give a throttled WARN naming the figure and the likely cause, and a ``peg_sequence: run
    health`` WARN on ``/diagnostics``; so does device data older than 2 s (the gripper driver's
    ``Robotiq2FGripperRobotInput``, once seen) and an F/T driver whose ``~netft_status`` (default
    ``/netft_driver/status``) says ``error: ...`` (its stream stale or flagged); an abort after it (a
    wait that timed out) names it first.
    ``~hardware_state_topic`` (str, ``/etasl_control_node/hardware_state``; '' = no wait) and
    ``~hardware_timeout`` (float, s wall, 30): the first state, ``WAIT_HARDWARE``, waits that long
    for the robot (first valid RSI datagram) and the controller running; else the run aborts with
    e.g. ``robot not connected: no RSI datagram on 0.0.0.0:49152 from 192.168.1.20:* for 30 s`` before anything moves.

:Topics:
    out: ``~state`` (std_msgs/String, latched): active state, on every transition;
    ``~structure`` (String JSON, latched): the machine's states and transitions
    (:func:`..sequence.graph.machine_structure`; ``rosrun etasl_ros_control smach_graph`` draws it);
    ``~progress`` (String JSON, one per placed peg); ``~result`` (String JSON, latched):
    ``{outcome, reason, pegs: [{peg, retries, time_s, state, scene_state, judged}], makespan_s,
    input_faults, inserted (the scene's count; null without a judge), pegs_asked, judged}`` (``makespan_s``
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
import time as _wall


def _config():
    """The sequence's configuration from the node's parameters."""
    import rospy

    from ..sequence.peg import PegSequenceConfig
    return PegSequenceConfig(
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
        hardware_timeout_s=float(rospy.get_param("~hardware_timeout", 30.0)),
        scene_state_topic=str(rospy.get_param("~scene_state_topic", "") or ""),
        scene_max_age_s=float(rospy.get_param("~scene_max_age", 3.0)),
        judge_timeout_s=float(rospy.get_param("~judge_timeout", 3.0)))


class CompileWatch:
    """The control node's compile state: its ``~compiling`` parameter (set while gcc runs, so a sequence that
    starts late still sees it) and its ``compiling task ...`` line on rosout; the controller wait covers it.

    Args:
        param: the control node's parameter (``<control node>/compiling``).
    """

    def __init__(self, param: str = "/etasl_control_node/compiling"):
        import rospy
        from rosgraph_msgs.msg import Log
        self.param = param
        self._said = ""
        self._sub = rospy.Subscriber("/rosout_agg", Log, self._cb, queue_size=50)

    @property
    def compiling(self) -> str:
        """The compile message while a compile runs, else ''."""
        import rospy
        try:
            p = rospy.get_param(self.param, "")
        except Exception:  # noqa: BLE001 - no master answer: the rosout line alone
            p = ""
        return (p if isinstance(p, str) else "") or self._said

    def _cb(self, m) -> None:
        from ..control.rosout_logging import COMPILE_ENDED, COMPILE_STARTED
        if m.msg.startswith(COMPILE_STARTED):
            self._said = m.msg
        elif m.msg.startswith(COMPILE_ENDED):
            self._said = ""

    def close(self) -> None:
        self._sub.unregister()


def wait_for_controller(cfg, listener, wait_s: float, compile_s: float) -> str:
    """Wait for ``activate_cmd``: ``wait_s`` [s wall], ``compile_s`` while the task compiles; '' or why not."""
    import rospy
    watch = CompileWatch(rospy.get_param("~control_node", "/etasl_control_node").rstrip("/") + "/compiling")
    try:
        t0 = _wall.monotonic()
        said = ""
        while not rospy.is_shutdown():
            try:
                rospy.wait_for_service(f"/{cfg.controller}/activate_cmd", timeout=0.5)
                return ""
            except rospy.ROSException:
                pass
            if listener.error:
                return f"controller {listener.error}"
            if watch.compiling and watch.compiling != said:
                said = watch.compiling
                rospy.loginfo("peg_sequence: waiting for the controller: the control node is %s", said)
            limit = compile_s if watch.compiling or said else wait_s
            if _wall.monotonic() - t0 > limit:
                what = f" (still {said} after {limit:g} s)" if watch.compiling else ""
                return f"controller {cfg.controller} not available{what}"
        return "shutdown"
    finally:
        watch.close()


def wait_for_gripper(timeout_s: float) -> bool:
    """A gripper driver status without communication fault (gFLT 0x09: still connecting) within ``timeout_s``."""
    import rospy

    from ..msg import Robotiq2FGripper_robot_input
    ready = threading.Event()

    def on_gripper(m) -> None:
        if m.gFLT != 0x09:
            ready.set()
    sub = rospy.Subscriber("Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, on_gripper, queue_size=1)
    w_end = _wall.monotonic() + timeout_s
    while not ready.wait(0.05) and not rospy.is_shutdown() and _wall.monotonic() < w_end:
        pass
    sub.unregister()
    return ready.is_set()


class HealthWatch:
    """The run's health while it runs: the scene judge's problems stop the run at once (first cause);
    the control node's braking/missed shares give throttled WARNs and a ``/diagnostics`` status."""

    def __init__(self, stop, judge, health, period_s: float = 0.2, device_max_age_s: float = 2.0):
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from ..msg import Robotiq2FGripper_robot_input
        from ..sequence.health import StaleWatch
        self.stop, self.judge, self.health, self.period_s = stop, judge, health, period_s
        from std_msgs.msg import String
        self.devices = StaleWatch({"gripper driver (Robotiq2FGripperRobotInput)": device_max_age_s})
        self.netft_status = ""
        self._diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=5)
        self._subs = [rospy.Subscriber("/diagnostics", DiagnosticArray, self._on_diag, queue_size=20),
                      rospy.Subscriber("Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, lambda m:
                                       self.devices.seen("gripper driver (Robotiq2FGripperRobotInput)",
                                                         _wall.monotonic()), queue_size=1),
                      # the F/T driver judges its own stream's age (its ~max_age): its status says it
                      rospy.Subscriber(rospy.get_param("~netft_status", "/netft_driver/status"), String,
                                       lambda m: setattr(self, "netft_status", m.data), queue_size=2)]
        if judge is not None:
            from std_msgs.msg import String
            self._subs.append(rospy.Subscriber(judge.topic, String, lambda m: judge.on_state(
                m.data, _wall.monotonic(), rospy.get_time()), queue_size=5))
        self.running = True
        threading.Thread(target=self._loop, name="health", daemon=True).start()

    def _on_diag(self, msg) -> None:
        import rospy
        mine = [st for st in msg.status if st.name.startswith("control_loop")]
        if not mine:
            return
        bad = self.health.on_diagnostics({st.name: {kv.key: kv.value for kv in st.values} for st in mine},
                                         {st.name: int(st.level) for st in mine}, _wall.monotonic())
        if bad:
            rospy.logwarn_throttle(10.0, f"peg_sequence: {bad}")

    def _loop(self) -> None:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        while self.running and not rospy.is_shutdown():
            scene = self.judge.problem(_wall.monotonic(), rospy.get_time()) if self.judge is not None else ""
            if scene and not self.stop.is_set():
                rospy.logerr(f"peg_sequence: {scene}: aborting")
                self.stop.set(scene)
            stale = "; ".join(self.devices.stale(_wall.monotonic()) +
                              ([f"F/T driver: {self.netft_status}"] if self.netft_status.startswith("error") else []))
            if stale:
                rospy.logwarn_throttle(10.0, f"peg_sequence: device data stale: {stale}")
                if not self.health.first_cause:
                    self.health.first_cause = f"device data stale: {stale}"
            text = scene or "; ".join(x for x in (self.health.current, stale and f"device data stale: {stale}") if x)
            level = DiagnosticStatus.ERROR if scene else DiagnosticStatus.WARN if text else DiagnosticStatus.OK
            arr = DiagnosticArray()
            arr.header.stamp = rospy.Time.now()
            arr.status = [DiagnosticStatus(level=level, name="peg_sequence: run health", message=text or "ok")]
            try:
                self._diag_pub.publish(arr)
            except rospy.ROSException:
                return
            _wall.sleep(self.period_s)


#: a fresh controller runs only ``global``; a run before this one on the same control node (bench/soak.py)
#: ended holding (``hold``, after an abort also a motion group), and ``+pickup_lineup_1`` beside ``hold`` never moves
CLEAR_GROUPS_CMD = "-global.*"


class LeftoverGroups:
    """The controller's latched ``active_groups``: what a run before this one left switched on."""

    def __init__(self, controller: str):
        import rospy
        from std_msgs.msg import String
        self.active = ""       # nothing heard: a fresh controller (or none yet)
        self._sub = rospy.Subscriber(f"/{controller}/active_groups", String,
                                     lambda m: setattr(self, "active", m.data), queue_size=1)

    def leftover(self) -> list[str]:
        return [g for g in self.active.split() if g != "global"]


def clear_groups(cfg, groups: LeftoverGroups) -> str:
    """Every group but ``global`` off before the run when an earlier run left some on; '' or why not."""
    import rospy

    from ..srv import Command
    left = groups.leftover()
    if not left:
        return ""
    rospy.loginfo("peg_sequence: groups left on by an earlier run switched off first: %s", " ".join(left))
    svc = f"/{cfg.controller}/activate_cmd"
    try:
        rospy.wait_for_service(svc, timeout=5.0)
        ok = rospy.ServiceProxy(svc, Command)(CLEAR_GROUPS_CMD).ok
    except (rospy.ROSException, rospy.ServiceException) as e:
        return f"activate_cmd '{CLEAR_GROUPS_CMD}' before the run failed: {e}"
    return "" if ok else f"activate_cmd '{CLEAR_GROUPS_CMD}' before the run refused by the controller"


def start_after(delay_s: float, cfg, groups: LeftoverGroups) -> str:
    """Wait ``delay_s`` [s ROS time], then :func:`clear_groups`; '' or why the run cannot start."""
    import rospy
    t_wait = rospy.get_time() + delay_s
    while not rospy.is_shutdown() and rospy.get_time() < t_wait:
        rospy.sleep(0.01)
    return clear_groups(cfg, groups)


def first_cause(reason: str, health) -> str:
    """An abort reason that names the health problem seen before a wait timed out."""
    if health.first_cause and "timeout" in reason and health.first_cause not in reason:
        return f"{health.first_cause} (then: {reason})"
    return reason


def _result(sm, outcome: str, progress, cfg, judge, health, t0: float, now: float) -> dict:
    reason = first_cause(sm.userdata.reason, health) if outcome != "succeeded" else ""
    inserted = judge.inserted_count() if judge is not None else None
    if outcome == "succeeded" and judge is not None and (inserted or 0) < cfg.n_pegs:
        # the world did not see it: never a success (the judge states should have caught it)
        outcome, reason = "aborted", f"scene counted {inserted} of {cfg.n_pegs} pegs inserted"
    return dict(outcome=outcome, reason=reason, pegs=progress.as_list(), makespan_s=now - t0,
                input_faults=progress.faults(), inserted=inserted, pegs_asked=cfg.n_pegs, judged=judge is not None)


def _publish_machine(sm, state_pub) -> None:
    """The machine's structure (latched ``~structure``) and its active state on every transition."""
    import rospy
    from std_msgs.msg import String

    from ..sequence.graph import machine_structure
    rospy.Publisher("~structure", String, queue_size=1, latch=True).publish(
        String(json.dumps(machine_structure(sm, rospy.get_name().strip("/")))))

    def on_transition(ud, states):
        state_pub.publish(String(" ".join(sm.get_active_states())))
    sm.register_transition_cb(on_transition)
    sm.register_start_cb(on_transition)
    state_pub.publish(String("WAITING"))


def main() -> None:
    import rospy
    from std_msgs.msg import String
    from std_srvs.srv import Trigger, TriggerResponse

    from ..exceptions import EtaslError
    from ..sequence.health import RunHealth, SceneJudge
    from ..sequence.peg import PegProgress, build_peg_machine
    from ..sequence.states import EventListener, StopFlag

    rospy.init_node("peg_sequence")
    import smach
    smach.set_loggers(rospy.loginfo, rospy.logwarn, lambda *a: None, rospy.logerr)  # no per-state debug spam
    cfg = _config()
    state_pub = rospy.Publisher("~state", String, queue_size=10, latch=True)
    progress_pub = rospy.Publisher("~progress", String, queue_size=10)
    result_pub = rospy.Publisher("~result", String, queue_size=1, latch=True)
    stop = StopFlag()

    def on_stop(_req):
        stop.set("stop requested")
        return TriggerResponse(success=True, message="stop requested")
    rospy.Service("~stop", Trigger, on_stop)

    listener = EventListener(f"/{cfg.controller}/e_event")
    groups = LeftoverGroups(cfg.controller)
    judge = SceneJudge(cfg.scene_state_topic, cfg.scene_max_age_s) if cfg.scene_state_topic else None
    health = RunHealth(float(rospy.get_param("~max_bad_share", 0.1)), float(rospy.get_param("~health_window", 10.0)))

    def on_progress(s: str) -> None:
        progress_pub.publish(String(s))
        p = json.loads(s)["progress"]
        judged = f", scene: {p.get('scene_state')}" if p.get("judged") else ", not judged (no scene)"
        rospy.loginfo("peg %d placed in %.2f s (retries %d%s)", p["peg"], p.get("time_s", 0.0), p["retries"], judged)
    progress = PegProgress(cfg.n_pegs, on_progress)
    try:
        sm = build_peg_machine(cfg, listener, stop, progress, rospy.get_time, judge)
    except (ValueError, EtaslError) as e:
        rospy.logfatal(f"peg_sequence: {e}")
        raise SystemExit(2) from None

    _publish_machine(sm, state_pub)

    def abort_before_start(reason: str) -> None:
        # nothing ran, so nothing was timed: the makespan is null (never 0), the reason says why
        rospy.logerr(f"peg_sequence: aborted before the start: {reason}")
        result_pub.publish(String(json.dumps({"outcome": "aborted", "reason": reason, "pegs": progress.as_list(),
                                              "makespan_s": None, "input_faults": [], "inserted": None,
                                              "pegs_asked": cfg.n_pegs, "judged": judge is not None})))
        rospy.spin()
    wait_s = float(rospy.get_param("~wait_timeout", 60.0))
    why = wait_for_controller(cfg, listener, wait_s, float(rospy.get_param("~compile_timeout", 600.0)))
    if why:
        return abort_before_start(why)
    if not wait_for_gripper(wait_s):
        return abort_before_start("gripper driver not communicating (no status without gFLT 0x09)")
    why = start_after(float(rospy.get_param("~start_delay", 0.5)), cfg, groups)
    if why:
        return abort_before_start(why)
    watch = HealthWatch(stop, judge, health)
    t0 = rospy.get_time()

    def run():
        try:
            outcome = sm.execute()
        except Exception as e:  # the machine must never take the node down
            outcome, sm.userdata.reason = "aborted", f"{type(e).__name__}: {e}"
        watch.running = False          # the run is over: a scene that stops now (shutdown) ends nothing
        result = _result(sm, outcome, progress, cfg, judge, health, t0, rospy.get_time())
        state_pub.publish(String(result["outcome"].upper()))
        result_pub.publish(String(json.dumps(result)))
        log = {"succeeded": rospy.loginfo, "preempted": rospy.logwarn}.get(result["outcome"], rospy.logerr)
        log("peg_sequence: %s %s", result["outcome"], result["reason"])    # preempted: the user stopped it
        if rospy.get_param("~exit_on_done", False):
            rospy.signal_shutdown("sequence done")

    th = threading.Thread(target=run, daemon=True)
    th.start()
    rospy.on_shutdown(lambda: (setattr(watch, "running", False), sm.request_preempt(), th.join(2.0)))
    rospy.spin()
