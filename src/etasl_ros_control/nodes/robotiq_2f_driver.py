"""ROS driver node for a Robotiq 2F gripper (Modbus TCP or RTU).

Subscribes ``Robotiq2FGripperRobotOutput``
(etasl_ros_control/Robotiq2FGripper_robot_output) and publishes
``Robotiq2FGripperRobotInput`` (etasl_ros_control/Robotiq2FGripper_robot_input)
at ``~rate``. The newest command is written in the next cycle and retried
until written. While the gripper is unreachable the last good status is
published with ``gFLT = 0x09`` (host-side communication fault) and the node
reconnects every ``~reconnect_period``; it never exits on a connection loss.

:ROS Parameters:
    - ``~transport`` (str, -, ``tcp``): ``tcp`` or ``rtu``.
    - ``~address`` (str, -, ``127.0.0.1``): Modbus TCP host.
    - ``~port`` (int, -, ``502``): Modbus TCP port.
    - ``~device`` (str, -, ``/dev/ttyUSB0``): serial device (rtu).
    - ``~baudrate`` (int, bit/s, ``115200``): serial speed (rtu, 8N1).
    - ``~unit`` (int, -, ``9``): Modbus unit id.
    - ``~rate`` (float, Hz, ``20``): status poll/publish rate.
    - ``~timeout`` (float, s, ``0.2``): Modbus response timeout.
    - ``~reconnect_period`` (float, s, ``0.5``): time between reconnect attempts.
"""
from __future__ import annotations

import logging
from typing import Optional

from etasl_ros_control.devices.robotiq import (
    COMM_FAULT, STATUS_FIELDS, GripperCommand, GripperStatus, RobotiqClient)
from etasl_ros_control.launching import publish_unless_shut_down


def _status_msg(status: GripperStatus, msg_type):
    msg = msg_type()
    for name in STATUS_FIELDS:
        setattr(msg, name, getattr(status, name))
    return msg


def main(argv: Optional[list] = None) -> None:
    """Run the driver until ROS shuts down."""
    import rospy
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.msg import Robotiq2FGripper_robot_input, Robotiq2FGripper_robot_output

    rospy.init_node("robotiq_2f_driver", argv=argv)
    logging.getLogger("pymodbus").setLevel(logging.CRITICAL)
    try:
        client = RobotiqClient(
            transport=str(rospy.get_param("~transport", "tcp")),
            address=str(rospy.get_param("~address", "127.0.0.1")),
            port=int(rospy.get_param("~port", 502)),
            device=str(rospy.get_param("~device", "/dev/ttyUSB0")),
            baudrate=int(rospy.get_param("~baudrate", 115200)),
            unit=int(rospy.get_param("~unit", 9)),
            timeout_s=float(rospy.get_param("~timeout", 0.2)),
            reconnect_period_s=float(rospy.get_param("~reconnect_period", 0.5)))
        rate_hz = float(rospy.get_param("~rate", 20.0))
        if not rate_hz > 0:
            raise EtaslError(f"~rate={rate_hz} must be > 0")
    except EtaslError as exc:
        rospy.logfatal("robotiq_2f_driver: %s", exc)
        raise SystemExit(1) from exc

    pub = rospy.Publisher("Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input,
                          queue_size=10)

    def on_command(msg) -> None:
        try:
            client.command(GripperCommand(rACT=msg.rACT, rGTO=msg.rGTO, rATR=msg.rATR,
                                          rPR=msg.rPR, rSP=msg.rSP, rFR=msg.rFR))
        except EtaslError as exc:
            rospy.logwarn_throttle(5.0, f"robotiq_2f_driver: command ignored: {exc}")

    rospy.Subscriber("Robotiq2FGripperRobotOutput", Robotiq2FGripper_robot_output, on_command,
                     queue_size=10)
    rospy.loginfo("robotiq_2f_driver: %s transport", client.transport)
    rate = rospy.Rate(rate_hz)
    was_connected: Optional[bool] = None
    while not rospy.is_shutdown():
        status = client.poll()
        if client.connected != was_connected:
            if client.connected:
                rospy.loginfo("robotiq_2f_driver: connected")
            else:
                rospy.logwarn("robotiq_2f_driver: gripper unreachable (gFLT=0x%02X): %s",
                              COMM_FAULT, client.last_error)
            was_connected = client.connected
        if not publish_unless_shut_down(pub, _status_msg(status, Robotiq2FGripper_robot_input)):
            break
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break
    client.close()
