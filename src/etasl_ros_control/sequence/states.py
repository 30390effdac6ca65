"""Thin rospy SMACH states over standalone-smach (what smach_ros would have given).

Every state has the outcomes ``succeeded``, ``aborted``, ``preempted`` (plus
any extra event outcomes), writes ``reason`` into userdata when it aborts,
checks preemption and the shared stop flag in every wait, and never raises.
Waits use ROS time (``rospy.get_time()``, i.e. ``/clock`` under
``use_sim_time``); a ROS time that stops advancing is caught by a wall-time
guard of ``wall_guard`` x the timeout.

e_event handling: one :class:`EventListener` subscribes to
``/<controller>/e_event`` for the whole machine and keeps every message with
a sequence number. :class:`ActivateCmd` takes the listener's cursor *before*
it calls ``activate_cmd``, so an event fired in the very cycle of the
activation is seen (the original's fresh ``wait_for_message`` missed it);
:class:`WaitForEvent` consumes events after the cursor.
"""
from __future__ import annotations

import collections
import threading
import time as _wall
from typing import Callable, Iterable, Mapping, Optional, Sequence

import numpy as np
import smach

from ..control.ros_messages import set_pose
from .pose_filter import average_pose, filter_scan_poses

OUTCOMES = ("succeeded", "aborted", "preempted")
ERROR_PREFIX = "error:"


def _now() -> float:
    import rospy
    return rospy.get_time()


class StopFlag:
    """A stop request shared by every state (set by the node's ``~stop`` service)."""

    def __init__(self) -> None:
        self._ev = threading.Event()
        self.reason = ""

    def set(self, reason: str = "stop requested") -> None:
        """Request the stop; the first reason stays (it names the first cause)."""
        if not self._ev.is_set():
            self.reason = reason
        self._ev.set()

    def clear(self) -> None:
        self._ev.clear()
        self.reason = ""

    def is_set(self) -> bool:
        return self._ev.is_set()


class EventListener:
    """Every e_event message, numbered; subscribed once, before any activation.

    Args:
        topic: ``/<controller>/e_event`` (std_msgs/String).
        maxlen: events kept.
    """

    def __init__(self, topic: str, maxlen: int = 1000):
        import rospy
        from std_msgs.msg import String
        self._cond = threading.Condition()
        self._events: collections.deque = collections.deque(maxlen=maxlen)   # (seq, ros time, payload)
        self._seq = 0
        self.cursor = 0
        self.error = ""
        self.topic = topic
        self._sub = rospy.Subscriber(topic, String, self._cb, queue_size=100)

    def _cb(self, msg) -> None:
        with self._cond:
            self._seq += 1
            self._events.append((self._seq, _now(), msg.data))
            if msg.data.startswith(ERROR_PREFIX) and not self.error:
                self.error = msg.data      # sticky: a controller fault is never skipped by mark()
            self._cond.notify_all()

    def mark(self) -> int:
        """Set the cursor to the newest event; later waits see only what comes after.

        Controller faults (``error: ...``) stay pending in ``error`` and abort every later wait.
        """
        with self._cond:
            self.cursor = self._seq
            return self.cursor

    def history(self) -> list[tuple[int, float, str]]:
        with self._cond:
            return list(self._events)

    def wait(self, payloads: Mapping[str, str], timeout_s: float, stop: Optional[StopFlag] = None,
             preempted: Callable[[], bool] = lambda: False, wall_guard: float = 3.0) -> tuple[str, str]:
        """Wait for one of ``payloads`` (payload -> outcome) after the cursor.

        Returns:
            (outcome, reason): the mapped outcome; ``aborted`` on timeout, stop or an
            ``error: ...`` event (reason says which); ``preempted``.
        """
        t_end = _now() + timeout_s
        w_end = _wall.monotonic() + wall_guard * timeout_s + 1.0
        with self._cond:
            while True:
                if self.error:
                    return "aborted", f"controller {self.error}"
                for seq, _, p in self._events:
                    if seq <= self.cursor:
                        continue
                    self.cursor = seq
                    if p in payloads:
                        return payloads[p], ""
                    if p.startswith(ERROR_PREFIX):
                        return "aborted", f"controller {p}"
                if stop is not None and stop.is_set():
                    return "aborted", stop.reason or "stop requested"
                if preempted():
                    return "preempted", "preempted"
                if _now() >= t_end or _wall.monotonic() >= w_end:
                    return "aborted", f"e_event timeout after {timeout_s:.1f} s waiting for " + \
                        " or ".join(repr(p) for p in payloads)
                self._cond.wait(0.01)


class _Base(smach.State):
    """Common outcomes/userdata; ``ud.reason`` set on abort."""

    def __init__(self, extra_outcomes: Sequence[str] = (), stop: Optional[StopFlag] = None):
        super().__init__(outcomes=list(OUTCOMES) + list(extra_outcomes), input_keys=[], output_keys=["reason"])
        self.stop = stop

    def _abort(self, ud, reason: str) -> str:
        ud.reason = reason
        return "aborted"

    def _interrupted(self, ud) -> Optional[str]:
        if self.stop is not None and self.stop.is_set():
            return self._abort(ud, self.stop.reason or "stop requested")
        if self.preempt_requested():
            self.service_preempt()
            return "preempted"
        return None


class WaitForEvent(_Base):
    """Wait for an e_event payload (payload -> outcome), timeout in ROS time [s]."""

    def __init__(self, listener: EventListener, events: Mapping[str, str] | str, timeout_s: float = 30.0,
                 stop: Optional[StopFlag] = None):
        events = {events: "succeeded"} if isinstance(events, str) else dict(events)
        super().__init__([o for o in set(events.values()) if o not in OUTCOMES], stop)
        self.listener, self.events, self.timeout_s = listener, events, float(timeout_s)

    def execute(self, ud) -> str:
        out, reason = self.listener.wait(self.events, self.timeout_s, self.stop, self.preempt_requested)
        if out == "preempted":
            self.service_preempt()
        if out == "aborted":
            return self._abort(ud, reason)
        return out


class ActivateCmd(WaitForEvent):
    """Call ``/<controller>/activate_cmd`` and (optionally) wait for an event it leads to.

    The listener's cursor is taken before the call, so a same-cycle event is not missed.

    Args:
        service: activate_cmd service name (etasl_ros_control/Command).
        command: e.g. ``"-global.hold +global.lift_1"``.
        events: payload(s) to wait for after the call (empty: return at once).
    """

    def __init__(self, listener: EventListener, service: str, command: str,
                 events: Mapping[str, str] | str | None = None, timeout_s: float = 30.0,
                 stop: Optional[StopFlag] = None, call_timeout_s: float = 5.0):
        super().__init__(listener, events or {}, timeout_s, stop)
        self.service, self.command, self.call_timeout_s = service, command, float(call_timeout_s)
        self._proxy = None

    def _call(self):
        """One activate_cmd call, the listener's cursor taken just before it; raises rospy's errors."""
        import rospy
        from ..srv import Command
        try:
            if self._proxy is None:
                rospy.wait_for_service(self.service, timeout=self.call_timeout_s)
                self._proxy = rospy.ServiceProxy(self.service, Command)
            self.listener.mark()
            return self._proxy(self.command)
        except (rospy.ROSException, rospy.ServiceException):
            self._proxy = None
            raise

    def execute(self, ud) -> str:
        import rospy
        intr = self._interrupted(ud)
        if intr:
            return intr
        if self.listener.error:
            return self._abort(ud, f"controller {self.listener.error}")
        try:
            resp = self._call()
        except (rospy.ROSException, rospy.ServiceException) as e:
            return self._abort(ud, f"activate_cmd '{self.command}' failed: {e}")
        if not resp.ok:
            return self._abort(ud, f"activate_cmd '{self.command}' refused by the controller")
        if not self.events:
            return "succeeded"
        return WaitForEvent.execute(self, ud)


class GripperCommand(_Base):
    """Command the Robotiq 2F and check the result on Robotiq2FGripperRobotInput.

    Activates the gripper first when it is not (gSTA != 3). Success: gPR echoes the
    request and the fingers stopped (gOBJ != 0); with ``expect_object`` the fingers
    must have stopped on an object while closing (gOBJ == 2). Any gFLT != 0 aborts, except
    the driver's communication fault 0x09, which aborts only when it lasts ``comm_grace_s``
    (a single Modbus timeout on a loaded host is not a broken gripper) or, while activating,
    the whole ``timeout_s`` (at start-up the driver may still be connecting).

    Args:
        position: rPR 0 (open) .. 255 (closed).
        speed, force: rSP, rFR (0..255).
        timeout_s: ROS time for the whole command [s].
    """

    def __init__(self, position: int, expect_object: bool = False, speed: int = 255, force: int = 100,
                 timeout_s: float = 5.0, stop: Optional[StopFlag] = None,
                 output_topic: str = "Robotiq2FGripperRobotOutput", input_topic: str = "Robotiq2FGripperRobotInput",
                 comm_grace_s: float = 1.0):
        super().__init__((), stop)
        self.comm_grace_s = float(comm_grace_s)
        import rospy
        from ..msg import Robotiq2FGripper_robot_input, Robotiq2FGripper_robot_output
        self._Out = Robotiq2FGripper_robot_output
        self.position, self.expect_object = int(position), bool(expect_object)
        self.speed, self.force, self.timeout_s = int(speed), int(force), float(timeout_s)
        self._cond = threading.Condition()
        self._status = None
        self._stamp = 0
        self._pub = rospy.Publisher(output_topic, Robotiq2FGripper_robot_output, queue_size=2, latch=True)
        self._sub = rospy.Subscriber(input_topic, Robotiq2FGripper_robot_input, self._cb, queue_size=5)

    def _cb(self, msg) -> None:
        with self._cond:
            self._status = msg
            self._stamp += 1
            self._cond.notify_all()

    def _wait(self, ud, pred: Callable, what: str, t_end: float, w_end: float) -> Optional[str]:
        comm_since = None
        with self._cond:
            while True:
                st = self._status
                if st is not None and st.gFLT == 0x09:          # driver: no communication (monotonic grace)
                    comm_since = comm_since if comm_since is not None else _wall.monotonic()
                    grace = self.timeout_s if what == "activating" else self.comm_grace_s
                    if _wall.monotonic() - comm_since > grace:
                        return self._abort(ud, f"gripper fault 0x09 (no communication) while {what}")
                    self._cond.wait(0.01)
                    continue
                comm_since = None
                # 0x05 "action delayed, activation first" is informational while activating
                if st is not None and st.gFLT != 0 and not (st.gFLT == 0x05 and what == "activating"):
                    return self._abort(ud, f"gripper fault 0x{st.gFLT:02X} while {what}")
                if st is not None and pred(st):
                    return None
                intr = self._interrupted(ud)
                if intr:
                    return intr
                if _now() >= t_end or _wall.monotonic() >= w_end:
                    return self._abort(ud, f"gripper timeout while {what}" +
                                       ("" if st is not None else " (no status)"))
                self._cond.wait(0.01)

    def execute(self, ud) -> str:
        t_end = _now() + self.timeout_s
        w_end = _wall.monotonic() + 3 * self.timeout_s + 1.0
        with self._cond:
            st = self._status
        if st is None or st.gACT != 1 or st.gSTA != 3:
            # reset, then activate without a motion request (rGTO 0), as the Robotiq manual does
            self._pub.publish(self._Out(rACT=0, rGTO=0, rATR=0, rPR=0, rSP=0, rFR=0))
            _wall.sleep(0.05)
            self._pub.publish(self._Out(rACT=1, rGTO=0, rATR=0, rPR=0, rSP=self.speed, rFR=self.force))
            r = self._wait(ud, lambda s: s.gACT == 1 and s.gSTA == 3, "activating", t_end, w_end)
            if r:
                return r
        with self._cond:
            seen = self._stamp
        self._pub.publish(self._Out(rACT=1, rGTO=1, rATR=0, rPR=self.position, rSP=self.speed, rFR=self.force))
        # a fresh status after the command, with the request echoed and the fingers stopped
        r = self._wait(ud, lambda s: self._stamp > seen and s.gPR == self.position and s.gOBJ != 0,
                       "closing" if self.position >= 128 else "opening", t_end, w_end)
        if r:
            return r
        with self._cond:
            st = self._status
        if self.expect_object and st.gOBJ != 2:
            return self._abort(ud, f"gripper closed without an object (gOBJ {st.gOBJ}, gPO {st.gPO})")
        return "succeeded"


class ScanRequest(_Base):
    """Request camera scans and publish the robust average of each part's poses.

    Calls the scene's (or camera pipeline's) scan service ``n_scans`` times,
    collects the PoseStamped each scan publishes on ``<camera_prefix>/<part>``,
    drops the non-finite poses and the outliers (:func:`filter_scan_poses`: more than
    ``pos_tol_m`` / ``ang_tol_rad`` from the median) and publishes the average of the
    rest on ``<out_prefix>/<part>`` (same frame), which the pose republisher reads.

    The camera is a device, so its timeouts are wall time (monotonic): before scanning,
    the state waits up to ``timeout_s`` for the camera topics of the required parts to be
    connected; poses lost anyway (the camera's end of a new connection may lag) are
    scanned again; a part in ``required`` that is not seen ``n_scans`` times within
    ``timeout_s`` aborts (``scan: no pose for <part>``), as does one with fewer than a strict majority
    of usable poses (``scan: <part>: only k of n poses usable ...``). Other parts are
    published when they have that majority and skipped otherwise. Every rejection is
    reported to ``on_faults`` (one dict per part and scan request: ``state, part, scans,
    nonfinite, outliers, used``), so the run report can list it.

    Args:
        service: scan service (std_srvs/Trigger).
        parts: every part to collect and publish.
        required: parts that must be found (default: all of ``parts``).
        n_scans: scans per request.
        timeout_s: wall time [s] to wait for the service, the connections and the poses.
        pos_tol_m: [m] largest distance of a usable pose from the median position.
        ang_tol_rad: [rad] largest angle of a usable pose from the medoid orientation.
        label: state name given in the fault records.
        on_faults: called with each fault record (from the state's thread).
        controller_error: returns the controller's pending ``error: ...`` ('' if none); a
            controller fault aborts the scan with that reason (it came first).
    """

    def __init__(self, service: str, parts: Iterable[str], n_scans: int = 8,
                 camera_prefix: str = "/camera/parts", out_prefix: str = "/camera/averaged",
                 timeout_s: float = 5.0, stop: Optional[StopFlag] = None,
                 required: Optional[Iterable[str]] = None, pos_tol_m: float = 0.005, ang_tol_rad: float = 0.05,
                 label: str = "", on_faults: Callable[[dict], None] = lambda d: None,
                 controller_error: Callable[[], str] = lambda: ""):
        super().__init__((), stop)
        import rospy
        from geometry_msgs.msg import PoseStamped
        self.service, self.parts, self.n_scans = service, list(parts), max(1, int(n_scans))
        self.required = list(self.parts if required is None else required)
        self.timeout_s, self.pos_tol_m, self.ang_tol_rad = float(timeout_s), float(pos_tol_m), float(ang_tol_rad)
        self.label, self.on_faults, self.controller_error = label, on_faults, controller_error
        self.min_good = self.n_scans // 2 + 1
        self._lock = threading.Condition()
        self._got: dict[str, list] = {p: [] for p in self.parts}
        self._collect = False
        self._subs = [rospy.Subscriber(f"{camera_prefix}/{p}", PoseStamped, self._cb, callback_args=p, queue_size=20)
                      for p in self.parts]
        self._pubs = {p: rospy.Publisher(f"{out_prefix}/{p}", PoseStamped, queue_size=2, latch=True)
                      for p in self.parts}
        self._proxy = None

    def _cb(self, msg, part: str) -> None:
        with self._lock:
            if self._collect:
                self._got[part].append(msg)
                self._lock.notify_all()

    def _request(self, ud, n: int) -> Optional[str]:
        """``n`` scans; the abort outcome on a failure, else None."""
        import rospy
        from std_srvs.srv import Trigger
        try:
            if self._proxy is None:
                rospy.wait_for_service(self.service, timeout=self.timeout_s)
                self._proxy = rospy.ServiceProxy(self.service, Trigger)
            for _ in range(n):
                r = self._proxy()
                if not r.success:
                    return self._abort(ud, f"scan refused: {r.message}")
        except (rospy.ROSException, rospy.ServiceException) as e:
            self._proxy = None
            return self._abort(ud, f"scan service {self.service} failed: {e}")
        return None

    def execute(self, ud) -> str:
        intr = self._interrupted(ud)
        if intr:
            return intr
        w_end = _wall.monotonic() + self.timeout_s
        subs = [sub for sub, p in zip(self._subs, self.parts) if p in self.required]
        while not all(sub.get_num_connections() > 0 for sub in subs) and _wall.monotonic() < w_end:
            intr = self._interrupted(ud)
            if intr:
                return intr
            _wall.sleep(0.01)
        with self._lock:
            for p in self.parts:
                self._got[p] = []
            self._collect = True
        try:
            return self._scan(ud)
        finally:
            with self._lock:
                self._collect = False

    def _scan(self, ud) -> str:
        # Poses published before the camera's side of a new connection is up are lost: when a
        # required part is short after a round, the missing scans are requested again (the
        # newest n_scans per part are used), until timeout_s.
        w_end = _wall.monotonic() + self.timeout_s
        n_request, extra = self.n_scans, 0
        while True:
            r = self._request(ud, n_request)
            if r:
                return r
            w_round = min(w_end, _wall.monotonic() + 0.5)
            w_optional = None        # the other parts get a short grace once the required ones are in
            with self._lock:
                while True:
                    intr = self._interrupted(ud)
                    if intr:
                        return intr
                    if self.controller_error():
                        return self._abort(ud, f"controller {self.controller_error()}")
                    now = _wall.monotonic()
                    if all(len(self._got[p]) >= self.n_scans for p in self.required):
                        if all(len(v) >= self.n_scans for v in self._got.values()):
                            break
                        w_optional = w_optional or now + 0.2
                        if now >= w_optional:
                            break
                    elif now >= w_round:
                        break
                    self._lock.wait(0.01)
                short = [p for p in self.required if len(self._got[p]) < self.n_scans]
                if not short:
                    got = {p: list(v) for p, v in self._got.items()}
                    break
                n_request = self.n_scans - min(len(self._got[p]) for p in short)
            if _wall.monotonic() >= w_end or extra >= 4 * self.n_scans:
                return self._abort(ud, f"scan: no pose for {', '.join(short)}")
            extra += n_request
        bad = []
        for p in self.parts:
            msgs = got[p][-self.n_scans:]
            if not msgs:
                continue
            good, nonfinite, outliers = filter_scan_poses(*pose_arrays(msgs), self.pos_tol_m, self.ang_tol_rad)
            n_good = int(np.count_nonzero(good))
            if nonfinite or outliers:
                self.on_faults({"state": self.label, "part": p, "scans": len(msgs), "nonfinite": nonfinite,
                                "outliers": outliers, "used": n_good if n_good >= self.min_good else 0})
            if n_good >= self.min_good:
                self._pubs[p].publish(average_pose_msgs([m for m, ok in zip(msgs, good) if ok]))
            elif p in self.required:
                bad.append(f"{p}: only {n_good} of {len(msgs)} poses usable ({nonfinite} non-finite, "
                           f"{outliers} outliers > {self.pos_tol_m * 1e3:.0f} mm / {self.ang_tol_rad:.2f} rad "
                           f"from the median)")
        if bad:
            return self._abort(ud, "scan: " + "; ".join(bad))
        return "succeeded"


def pose_arrays(msgs: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n x 3) [m] and quaternions (n x 4, x y z w) of PoseStamped messages."""
    P = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in msgs], float)
    Q = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
                  for m in msgs], float)
    return P.reshape(-1, 3), Q.reshape(-1, 4)


def average_pose_msgs(msgs: Sequence) -> object:
    """Average PoseStamped messages of one frame (:func:`.pose_filter.average_pose`); header of the last."""
    from geometry_msgs.msg import PoseStamped
    p, q = average_pose(*pose_arrays(msgs))
    out = PoseStamped()
    out.header = msgs[-1].header
    set_pose(out.pose, p, q)
    return out


class WaitForHardware(_Base):
    """Wait until the robot hardware is ready, before anything moves.

    Ready: the control node's ``~hardware_state`` (std_msgs/String, latched) reads
    ``running`` (the robot's first valid datagram came and no fault is pending) and
    every controller in ``controllers`` is ``running`` (``list_controllers``).
    The timeout is wall time [s] (a device wait: without the robot nothing paces ROS
    time). The reason on timeout names what is missing, e.g.
    ``robot not connected: no RSI datagram on 0.0.0.0:49152 from 192.168.1.20:* for 30 s``.

    Args:
        state_topic: the control node's ``~hardware_state``.
        controllers: controller names that must be running.
        timeout_s: wall time [s].
        list_service: ``/controller_manager/list_controllers``.
    """

    def __init__(self, state_topic: str = "/etasl_control_node/hardware_state", controllers: Sequence[str] = (),
                 timeout_s: float = 30.0, list_service: str = "/controller_manager/list_controllers",
                 stop: Optional[StopFlag] = None, poll_s: float = 0.2):
        super().__init__((), stop)
        self.state_topic, self.controllers = state_topic, list(controllers)
        self.timeout_s, self.list_service, self.poll_s = float(timeout_s), list_service, float(poll_s)
        self.last_state: Optional[str] = None
        self.last_controllers: dict[str, str] = {}

    def _controller_states(self) -> Optional[dict[str, str]]:
        import rospy
        from ..srv import ListControllers
        try:
            rospy.wait_for_service(self.list_service, timeout=self.poll_s)
            r = rospy.ServiceProxy(self.list_service, ListControllers)()
        except (rospy.ROSException, rospy.ServiceException):
            return None
        return {c.name: c.state for c in r.controller}

    def reason(self) -> str:
        """Why the hardware is not ready (the abort reason after ``timeout_s``)."""
        st, t = self.last_state, self.timeout_s
        if st is None:
            return f"robot not connected: no hardware state on {self.state_topic} for {t:g} s " \
                   f"(is the control node running?)"
        if st.startswith("waiting for robot: "):
            return f"robot not connected: {st[len('waiting for robot: '):]} for {t:g} s"
        if st != "running":
            return f"robot not ready: {st} (for {t:g} s)"
        missing = {n: self.last_controllers.get(n, "not loaded") for n in self.controllers
                   if self.last_controllers.get(n) != "running"}
        return f"controllers not running after {t:g} s: " + ", ".join(f"{n} ({s})" for n, s in missing.items())

    def execute(self, ud) -> str:
        import rospy
        from std_msgs.msg import String
        got = threading.Event()

        def cb(msg) -> None:
            self.last_state = msg.data
            got.set()
        sub = rospy.Subscriber(self.state_topic, String, cb, queue_size=1)
        try:
            w_end = _wall.monotonic() + self.timeout_s
            while True:
                intr = self._interrupted(ud)
                if intr:
                    return intr
                if self.last_state == "running":
                    states = self._controller_states()
                    if states is not None:
                        self.last_controllers = states
                        if all(states.get(n) == "running" for n in self.controllers):
                            return "succeeded"
                if _wall.monotonic() >= w_end:
                    return self._abort(ud, self.reason())
                got.wait(self.poll_s)
                got.clear()
        finally:
            sub.unregister()


class TriggerCall(_Base):
    """Call a std_srvs/Trigger service (e.g. the NetF/T bias); ``optional`` skips a missing one."""

    def __init__(self, service: str, optional: bool = True, timeout_s: float = 2.0,
                 stop: Optional[StopFlag] = None):
        super().__init__((), stop)
        self.service, self.optional, self.timeout_s = service, bool(optional), float(timeout_s)

    def execute(self, ud) -> str:
        import rospy
        from std_srvs.srv import Trigger
        intr = self._interrupted(ud)
        if intr:
            return intr
        try:
            rospy.wait_for_service(self.service, timeout=self.timeout_s)
            r = rospy.ServiceProxy(self.service, Trigger)()
        except (rospy.ROSException, rospy.ServiceException) as e:
            why = f"{self.service} failed: {e}"
        else:
            if r.success:
                return "succeeded"
            why = f"{self.service}: {r.message}"
        if not self.optional:
            return self._abort(ud, why)
        rospy.logwarn(f"{type(self).__name__}: {why} (optional: the sequence goes on)")
        return "succeeded"


class SceneCheck(_Base):
    """The world's judge confirms a step: wait (wall time) until ``verdict()`` is true.

    ``verdict() -> (ok, why_not)`` reads the scene's latest state (:class:`.health.SceneJudge`);
    ``problem() -> str`` says when the scene stopped judging (an error status or no state),
    which aborts at once. On timeout the reason is the last ``why_not``.

    Args:
        verdict: the step's check.
        problem: the judge's health ('' when it judges).
        timeout_s: wall time [s] the scene may take to show the step.
        wait: blocks until the next state or the given time [s] (e.g. ``SceneJudge.wait``).
    """

    def __init__(self, verdict: Callable[[], tuple[bool, str]], problem: Callable[[], str], timeout_s: float = 3.0,
                 stop: Optional[StopFlag] = None, wait: Callable[[float], None] = _wall.sleep):
        super().__init__((), stop)
        self.verdict, self.problem, self.timeout_s, self._wait = verdict, problem, float(timeout_s), wait

    def execute(self, ud) -> str:
        w_end = _wall.monotonic() + self.timeout_s
        while True:
            intr = self._interrupted(ud)
            if intr:
                return intr
            bad = self.problem()
            if bad:
                return self._abort(ud, bad)
            ok, why = self.verdict()
            if ok:
                return "succeeded"
            if _wall.monotonic() >= w_end:
                return self._abort(ud, f"{why} (for {self.timeout_s:g} s)")
            self._wait(0.05)


class Callback(_Base):
    """Run ``fn(ud) -> outcome`` (bookkeeping states: retry counters, results)."""

    def __init__(self, fn: Callable, extra_outcomes: Sequence[str] = (), stop: Optional[StopFlag] = None):
        super().__init__(extra_outcomes, stop)
        self.fn = fn

    def execute(self, ud) -> str:
        try:
            return self.fn(ud)
        except Exception as e:  # never raise out of the machine
            return self._abort(ud, f"{type(e).__name__}: {e}")
