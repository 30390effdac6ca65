"""ROS driver node for an ATI Net F/T sensor (RDT over UDP).

Starts RDT streaming and publishes every record (the sensor's rate), or at
most ``~rate`` records per second, on ``netft_data`` as
geometry_msgs/WrenchStamped, or geometry_msgs/Wrench with
``~wrench_type: plain`` (what an eTaSL Wrench input subscribes). Force [N]
and torque [N·m] are in the sensor frame ``~frame_id``.

Faults: until the first record arrives the start request is repeated every
0.5 s (status ``waiting for data``). Once data has flowed, no record for
``~max_age`` (monotonic wall time) or 25 consecutive bad datagrams stops
publishing and latches ``error: <reason>`` on ``~status``; the services
keep answering and ``~restart`` restarts streaming. Bad datagrams are
dropped (the last good record stays) and counted; sequence gaps are counted.

:ROS Parameters:
    - ``~address`` (str, -, ``192.168.1.1``): sensor IP.
    - ``~port`` (int, -, ``49152``): sensor RDT port.
    - ``~rate`` (float, Hz, ``0``): maximal publish rate; 0 publishes every record.
    - ``~frame_id`` (str, -, ``ft_sensor``): header frame of WrenchStamped.
    - ``~wrench_type`` (str, -, ``stamped``): ``stamped`` or ``plain``.
    - ``~max_age`` (float, s, ``0.1``): data older than this is an error.
    - ``~counts_per_force`` (float, counts/N, ``1e6``).
    - ``~counts_per_torque`` (float, counts/(N·m), ``1e6``).

:ROS Topics:
    - ``netft_data`` (geometry_msgs/WrenchStamped or Wrench): published.
    - ``~status`` (std_msgs/String, latched): ``ok``, ``waiting for data`` or
      ``error: <reason>``, published on change (counters are logged at debug
      level once per second).

:ROS Services:
    - ``~bias`` (std_srvs/Trigger): sends the sensor's bias request (0x42),
      so later records read zero for the current load; fails while in error.
    - ``~restart`` (std_srvs/Trigger): clears an error and restarts streaming.
"""
from __future__ import annotations

import threading
import time
from typing import Optional

from etasl_ros_control.devices.netft import COUNTS_PER_FORCE, COUNTS_PER_TORQUE, NetFTClient

PERSISTENT_FAULT_CYCLES = 25
RESTART_PERIOD_S = 0.5
WRENCH_TYPES = ("stamped", "plain")


class _State:
    """Driver state shared between the receive loop and the service threads."""

    def __init__(self):
        self.lock = threading.Lock()
        self.status = "waiting for data"
        self.restart_requested = False


def main(argv: Optional[list] = None) -> None:
    """Run the driver until ROS shuts down."""
    import rospy
    from geometry_msgs.msg import Wrench, WrenchStamped
    from std_msgs.msg import String
    from std_srvs.srv import Trigger, TriggerResponse

    from etasl_ros_control.exceptions import EtaslError

    rospy.init_node("netft_driver", argv=argv)
    try:
        wrench_type = str(rospy.get_param("~wrench_type", "stamped"))
        if wrench_type not in WRENCH_TYPES:
            raise EtaslError(f"~wrench_type '{wrench_type}'; valid: {', '.join(WRENCH_TYPES)}")
        rate_hz = float(rospy.get_param("~rate", 0.0))
        if rate_hz < 0:
            raise EtaslError(f"~rate={rate_hz} must be >= 0")
        client = NetFTClient(address=str(rospy.get_param("~address", "192.168.1.1")),
                             port=int(rospy.get_param("~port", 49152)),
                             max_age_s=float(rospy.get_param("~max_age", 0.1)),
                             counts_per_force=float(rospy.get_param("~counts_per_force",
                                                                    COUNTS_PER_FORCE)),
                             counts_per_torque=float(rospy.get_param("~counts_per_torque",
                                                                     COUNTS_PER_TORQUE)))
    except (EtaslError, OSError, ValueError) as exc:
        rospy.logfatal("netft_driver: %s", exc)
        raise SystemExit(1) from exc
    frame_id = str(rospy.get_param("~frame_id", "ft_sensor"))
    stamped = wrench_type == "stamped"
    pub = rospy.Publisher("netft_data", WrenchStamped if stamped else Wrench, queue_size=10)
    status_pub = rospy.Publisher("~status", String, queue_size=1, latch=True)
    state = _State()

    def set_status(text: str) -> None:
        with state.lock:
            changed = text != state.status
            state.status = text
        if changed:
            (rospy.logerr if text.startswith("error") else rospy.loginfo)("netft_driver: %s", text)
            status_pub.publish(String(data=text))

    def on_bias(_req) -> TriggerResponse:
        with state.lock:
            status = state.status
        if status != "ok":
            return TriggerResponse(success=False, message=f"not biased: {status}")
        ok = client.bias()
        return TriggerResponse(success=ok, message="bias request sent" if ok else "send failed")

    def on_restart(_req) -> TriggerResponse:
        with state.lock:
            state.restart_requested = True
        return TriggerResponse(success=True, message="restarting streaming")

    rospy.Service("~bias", Trigger, on_bias)
    rospy.Service("~restart", Trigger, on_restart)
    status_pub.publish(String(data=state.status))

    msg_s = WrenchStamped()
    msg_s.header.frame_id = frame_id
    msg_p = msg_s.wrench
    min_period = 1.0 / rate_hz if rate_hz > 0 else 0.0
    timeout_s = min(client.max_age_s / 4.0, 0.05)
    client.start_streaming()
    last_start = time.monotonic()
    last_pub = -float("inf")
    last_report = time.monotonic()
    bad_run = 0
    try:
        while not rospy.is_shutdown():
            with state.lock:
                restart, state.restart_requested = state.restart_requested, False
            if restart:
                client.start_streaming()
                last_start = time.monotonic()
                bad_run = 0
                set_status("waiting for data")
            bad_before = client.bad_packets
            rec = client.receive(timeout_s)
            now = time.monotonic()
            with state.lock:
                status = state.status
            if rec is None:
                if client.bad_packets != bad_before:
                    bad_run += 1
                if status == "waiting for data" and now - last_start >= RESTART_PERIOD_S:
                    client.start_streaming()
                    last_start = now
                elif status == "ok":
                    if client.stale():
                        set_status(f"error: no RDT data for {client.age_s():.3f} s "
                                   f"(max_age {client.max_age_s} s)")
                    elif bad_run >= PERSISTENT_FAULT_CYCLES:
                        set_status(f"error: {bad_run} consecutive bad RDT datagrams")
            else:
                bad_run = 0
                if status == "waiting for data":
                    set_status("ok")
                    status = "ok"
                if status == "ok" and now - last_pub >= min_period:
                    force, torque = client.wrench(rec)
                    msg_p.force.x, msg_p.force.y, msg_p.force.z = force
                    msg_p.torque.x, msg_p.torque.y, msg_p.torque.z = torque
                    if stamped:
                        msg_s.header.stamp = rospy.Time.now()
                        pub.publish(msg_s)
                    else:
                        pub.publish(msg_p)
                    last_pub = now
            if now - last_report >= 1.0:
                last_report = now
                rospy.logdebug("netft_driver: packets %d bad %d gaps %d lost %d status_errors %d",
                               client.packets, client.bad_packets, client.gaps, client.lost,
                               client.status_errors)
    except rospy.ROSInterruptException:
        pass
    finally:
        client.close()
