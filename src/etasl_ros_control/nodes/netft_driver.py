"""ROS driver node for an ATI Net F/T sensor (RDT over UDP).

Starts RDT streaming and publishes every record (the sensor's rate), or at
most ``~rate`` records per second, on ``netft_data`` as
geometry_msgs/WrenchStamped, or geometry_msgs/Wrench with
``~wrench_type: plain`` (what an eTaSL Wrench input subscribes). Force [N]
and torque [N·m] are in the sensor frame ``~frame_id``.

Faults: until the first record arrives the start request is repeated every
0.5 s (status ``waiting for data``). A record whose RDT status word has error
bits (anything but 0 and the monitor-condition warning 0x80010000) is the sensor
flagging its own data: it is not published, ``~status`` becomes ``error: sensor
status 0x........: <the bits' names>`` at once, and every bit is counted. Once data
has flowed, no good record for ``~max_age`` (monotonic wall time) or 25 consecutive
bad datagrams is an error as well. Nothing is published while in error, so a
controller that takes ``netft_data`` as an input sees it go stale and its stale-input
rule applies. Recovery is automatic: ``~recover_after`` good records in a row bring
the status back to ``ok`` (logged as a WARN with the error it ends); while silent in
error the start request is repeated every 0.5 s. ``~restart`` still restarts streaming
explicitly. Bad datagrams are dropped (the last good record stays) and counted;
sequence gaps are counted. A shutdown (SIGINT) is never reported as a sensor error.

:ROS Parameters:
    - ``~address`` (str, -, ``192.168.1.1``): sensor IP.
    - ``~port`` (int, -, ``49152``): sensor RDT port.
    - ``~rate`` (float, Hz, ``0``): maximal publish rate; 0 publishes every record.
    - ``~frame_id`` (str, -, ``ft_sensor``): header frame of WrenchStamped.
    - ``~wrench_type`` (str, -, ``stamped``): ``stamped`` or ``plain``.
    - ``~max_age`` (float, s, ``0.1``): data older than this is an error.
    - ``~recover_after`` (int, -, ``25``): good records in a row that end an error.
    - ``~counts_per_force`` (float, counts/N, ``1e6``).
    - ``~counts_per_torque`` (float, counts/(N·m), ``1e6``).

:ROS Topics:
    - ``netft_data`` (geometry_msgs/WrenchStamped or Wrench): published.
    - ``~status`` (std_msgs/String, latched): ``ok``, ``waiting for data`` or
      ``error: <reason>``, published on change (counters are logged at debug
      level once per second and answered by ``~stats``).

:ROS Services:
    - ``~bias`` (std_srvs/Trigger): sends the sensor's bias request (0x42),
      so later records read zero for the current load; fails while in error.
    - ``~restart`` (std_srvs/Trigger): clears an error and restarts streaming.
    - ``~stats`` (std_srvs/Trigger): the counters as JSON in ``message``: ``status``,
      ``packets``, ``bad_packets``, ``gaps``, ``lost``, ``status_errors``, ``status_warnings``,
      ``status_bits`` ({bit name: records}), ``last_status`` (hex), ``errors``, ``recoveries``.

The node converts messages only; the loop's rules are
:class:`etasl_ros_control.devices.netft_driver.NetFTDriver`.
"""
from __future__ import annotations

import time
from typing import Optional

from etasl_ros_control.devices.netft import COUNTS_PER_FORCE, COUNTS_PER_TORQUE, NetFTClient
from etasl_ros_control.launching import publish_unless_shut_down

PERSISTENT_FAULT_CYCLES = 25
WRENCH_TYPES = ("stamped", "plain")


def _make_driver(rospy):
    """(driver, client, wrench_type) from the node's parameters; exits 1 with the reason on a bad one."""
    from etasl_ros_control.devices.netft import RdtHealth
    from etasl_ros_control.devices.netft_driver import NetFTDriver
    from etasl_ros_control.exceptions import EtaslError
    try:
        wrench_type = str(rospy.get_param("~wrench_type", "stamped"))
        if wrench_type not in WRENCH_TYPES:
            raise EtaslError(f"~wrench_type '{wrench_type}'; valid: {', '.join(WRENCH_TYPES)}")
        client = NetFTClient(address=str(rospy.get_param("~address", "192.168.1.1")),
                             port=int(rospy.get_param("~port", 49152)),
                             max_age_s=float(rospy.get_param("~max_age", 0.1)),
                             counts_per_force=float(rospy.get_param("~counts_per_force",
                                                                    COUNTS_PER_FORCE)),
                             counts_per_torque=float(rospy.get_param("~counts_per_torque",
                                                                     COUNTS_PER_TORQUE)))
        driver = NetFTDriver(client, RdtHealth(PERSISTENT_FAULT_CYCLES, int(rospy.get_param("~recover_after", 25))),
                             rate_hz=float(rospy.get_param("~rate", 0.0)))
    except (EtaslError, OSError, ValueError) as exc:
        rospy.logfatal("netft_driver: %s", exc)
        raise SystemExit(1) from exc
    return driver, client, wrench_type


class _StatusPublisher:
    """Logs and latches the driver's state on a change (never during shutdown: not the sensor's fault)."""

    def __init__(self, rospy, driver):
        from std_msgs.msg import String
        self.rospy, self.driver, self.String = rospy, driver, String
        self.pub = rospy.Publisher("~status", String, queue_size=1, latch=True)
        self.published = driver.status

    def latch(self) -> None:
        self.pub.publish(self.String(data=self.driver.status))

    def __call__(self, event: str) -> None:
        rospy, text = self.rospy, self.driver.status
        if text == self.published or rospy.is_shutdown():
            return
        was, self.published = self.published, text
        if event == "recovered":
            rospy.logwarn("netft_driver: recovered after %d good records in a row (was: %s)",
                          self.driver.health.recover_after, was)
        elif text.startswith("error"):
            rospy.logerr("netft_driver: %s", text)
        else:
            rospy.loginfo("netft_driver: %s", text)
        self.pub.publish(self.String(data=text))


def _services(rospy, driver) -> None:
    import json

    from std_srvs.srv import Trigger, TriggerResponse

    def on_bias(_req) -> TriggerResponse:
        ok, message = driver.bias()
        return TriggerResponse(success=ok, message=message)

    def on_restart(_req) -> TriggerResponse:
        driver.request_restart()
        return TriggerResponse(success=True, message="restarting streaming")

    def on_stats(_req) -> TriggerResponse:
        return TriggerResponse(success=True, message=json.dumps(driver.stats()))

    rospy.Service("~bias", Trigger, on_bias)
    rospy.Service("~restart", Trigger, on_restart)
    rospy.Service("~stats", Trigger, on_stats)


def _loop(rospy, driver, publish_status, pub, msg_s, stamped: bool) -> None:
    """Receive, judge and publish records until ROS shuts down."""
    import json
    msg_p = msg_s.wrench
    driver.start(time.monotonic())
    last_report = time.monotonic()
    while not rospy.is_shutdown():
        if driver.restart_if_requested(time.monotonic()):
            publish_status("restart")
        rec = driver.receive()
        if rospy.is_shutdown():
            break
        now = time.monotonic()
        step = driver.process(rec, now)
        if step.event:
            publish_status(step.event)
        if step.force_N is not None:
            msg_p.force.x, msg_p.force.y, msg_p.force.z = step.force_N
            msg_p.torque.x, msg_p.torque.y, msg_p.torque.z = step.torque_Nm
            if stamped:
                msg_s.header.stamp = rospy.Time.now()
                sent = publish_unless_shut_down(pub, msg_s)
            else:
                sent = publish_unless_shut_down(pub, msg_p)
            if not sent:
                break
        if now - last_report >= 1.0:
            last_report = now
            rospy.logdebug("netft_driver: %s", json.dumps(driver.stats()))


def main(argv: Optional[list] = None) -> None:
    """Run the driver until ROS shuts down."""
    import rospy
    from geometry_msgs.msg import Wrench, WrenchStamped

    rospy.init_node("netft_driver", argv=argv)
    driver, client, wrench_type = _make_driver(rospy)
    stamped = wrench_type == "stamped"
    pub = rospy.Publisher("netft_data", WrenchStamped if stamped else Wrench, queue_size=10)
    publish_status = _StatusPublisher(rospy, driver)
    _services(rospy, driver)
    publish_status.latch()
    msg_s = WrenchStamped()
    msg_s.header.frame_id = str(rospy.get_param("~frame_id", "ft_sensor"))
    try:
        _loop(rospy, driver, publish_status, pub, msg_s, stamped)
    except rospy.ROSInterruptException:
        pass
    finally:
        client.close()
