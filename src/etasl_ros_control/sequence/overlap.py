"""Sequence states that overlap the gripper with the motion (cycle time; docs/cycle_time.md).

* :class:`GripperSend`: send a gripper request and end on the first fresh status that echoes it
  (gPR) with the fingers ``RELEASE_CLEAR_COUNTS`` (2 mm) off the peg, while they still move: the
  release (``RELEASE_i``) ends there and the retract starts with the fingers opening (the scene
  lets the peg go on that status, :func:`~etasl_ros_control.devices.scene_sim.gripper_closed`); the
  next close (``OPEN_i`` of the next peg) waits for the fingers open.

The close overlaps the close-in without a new state: ``CLOSEIN_i`` waits for the task's
``fingers_around_i`` event (the peg between the fingers), ``CLOSE_i`` ends on gOBJ 2 (object
detected) and ``GRASPED_i`` on the close-in's own event (the grasp pose reached; usually already
there, the listener keeps it).

:class:`SharedActivateCmd` keeps one persistent activate_cmd connection for the machine;
:class:`PrimedWaitForHardware` subscribes to the hardware state when the machine is built.
"""
from __future__ import annotations

import threading

from .states import ActivateCmd, GripperCommand, WaitForHardware, _now, _wall

__all__ = ["GripperSend", "PrimedWaitForHardware", "SharedActivateCmd", "RELEASE_CLEAR_COUNTS"]

_PROXIES: dict = {}
_PROXIES_LOCK = threading.Lock()


class SharedActivateCmd(ActivateCmd):
    """:class:`~.states.ActivateCmd` over one persistent activate_cmd connection shared by every state.

    Each state of the machine calls the service once per peg; a proxy per state pays the master look-up
    and a TCP connection on every activation (dead time between a gripper status and the next motion).
    The shared connection is opened once the service is there (:meth:`_connect` waits up to
    ``call_timeout_s`` for it: a controller that comes late is waited for, never called through a stale
    proxy). A call that fails on the connection (the controller restarted, the service re-registered)
    closes it and is sent once more on a fresh one after the service is back; only that second failure
    aborts, with the base class's reason.
    """

    def _connect(self):
        """The shared persistent proxy, opened once the service answers the master (waits up to
        ``call_timeout_s``); raises rospy.ROSException when it does not come."""
        import rospy
        from ..srv import Command
        with _PROXIES_LOCK:
            proxy = _PROXIES.get(self.service)
        if proxy is not None:
            return proxy
        rospy.wait_for_service(self.service, timeout=self.call_timeout_s)
        proxy = rospy.ServiceProxy(self.service, Command, persistent=True)
        with _PROXIES_LOCK:
            return _PROXIES.setdefault(self.service, proxy)

    def _drop(self, proxy) -> None:
        """Forget and close ``proxy`` (if it is still the shared one, no other state opened a newer one)."""
        with _PROXIES_LOCK:
            if _PROXIES.get(self.service) is proxy:
                del _PROXIES[self.service]
        if proxy is not None:
            proxy.close()

    def _call(self):
        """One activate_cmd call; a failure on the shared connection is retried once on a fresh one.

        The listener's cursor is taken once, before the first try: an event of a first call that got
        through is kept."""
        import rospy
        self.listener.mark()
        proxy = self._connect()
        try:
            return proxy(self.command)
        except (rospy.ROSException, rospy.ServiceException) as e:
            self._drop(proxy)
            rospy.logwarn(f"activate_cmd '{self.command}' failed ({e}): reconnecting")
        proxy = self._connect()
        try:
            return proxy(self.command)
        except (rospy.ROSException, rospy.ServiceException):
            self._drop(proxy)
            raise


#: [counts] the fingers opened this far from where they held the peg before a release ends (the 2F-85:
#: 255 counts over 85 mm, so 6 counts = 2 mm, 1 mm each side, about 13 ms at full speed): the peg is
#: free of them when the retract starts, whenever the world reads the opening request
RELEASE_CLEAR_COUNTS = 6


class GripperSend(GripperCommand):
    """Send rPR ``position`` and succeed on the first status after it that echoes the request (gPR);
    an opening (rPR < 128) also waits for the fingers ``clear_counts`` off where they were (gPO), or
    stopped (gOBJ != 0).

    Faults and timeouts as :class:`~.states.GripperCommand`. A gripper that is not activated yet is
    activated first and the whole stroke is awaited (:meth:`GripperCommand.execute`).
    """

    def __init__(self, position: int, *args, clear_counts: int = RELEASE_CLEAR_COUNTS, **kwargs):
        super().__init__(position, *args, **kwargs)
        self.clear_counts = int(clear_counts)

    def execute(self, ud) -> str:
        with self._cond:
            st = self._status
            seen = self._stamp
        if st is None or st.gACT != 1 or st.gSTA != 3:
            return super().execute(ud)
        t_end = _now() + self.timeout_s
        w_end = _wall.monotonic() + 3 * self.timeout_s + 1.0
        po0, opening = st.gPO, self.position < 128
        self._pub.publish(self._Out(rACT=1, rGTO=1, rATR=0, rPR=self.position, rSP=self.speed, rFR=self.force))

        def done(s) -> bool:
            clear = not opening or s.gPO <= po0 - self.clear_counts or s.gOBJ != 0
            return self._stamp > seen and s.gPR == self.position and clear
        r = self._wait(ud, done, "closing" if not opening else "opening", t_end, w_end)
        return r or "succeeded"


class PrimedWaitForHardware(WaitForHardware):
    """:class:`~.states.WaitForHardware` subscribed to the hardware state from construction on.

    The machine is built before the run starts; subscribing then moves the connection set-up and the
    latched state's delivery (hundreds of ms on a loaded host) out of the makespan. The checks, the
    timeout and the reasons are the base class's.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        import rospy
        from std_msgs.msg import String

        def cb(msg) -> None:
            self.last_state = msg.data
        self._primed = rospy.Subscriber(self.state_topic, String, cb, queue_size=1)
