"""Robotiq 2F gripper simulator as a process (Modbus TCP on 127.0.0.1, or RTU).

Command line (works with and without ROS)::

    robotiq_2f_simulator [--no-ros] [--transport tcp|rtu] [--port 502]
        [--device PATH | --link PATH] [--baudrate 115200] [--unit 0]
        [--activation-time 0.5] [--travel-time-slow 4.25] [--travel-time-fast 0.57]
        [--object-at COUNTS]

With ``--transport rtu`` and no ``--device`` a virtual null-modem (two
pseudo-terminals) is created; the client-side path is printed and, with
``--link``, symlinked. Once serving, one line ``READY tcp <port>`` or
``READY rtu <client device>`` is printed on stdout.

With ROS, the scene can move an object between the fingers:

:ROS Topics:
    - ``~object_position`` (std_msgs/Float64, counts 0..255): finger
      position at which an object is touched; NaN or < 0 means no object.
    - ``~mute`` (std_msgs/Bool): True stops answering Modbus requests.
    - out ``~status`` (etasl_ros_control/Robotiq2FGripper_robot_input, at ``~status_rate`` Hz,
      default 20, 0 = off, and within 5 ms of every change of gACT/gSTA/gPR/gOBJ/gFLT): the gripper's
      own state (fingers, object), what a simulated world outside the host's launch needs (the host
      sees it only through its driver).
"""
from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
from typing import Optional

from etasl_ros_control.devices.robotiq_sim import (ACTIVATION_TIME_S, TRAVEL_TIME_FAST_S, TRAVEL_TIME_SLOW_S,
                                                   GripperModel, PtyNullModem, RobotiqSimulator)
from etasl_ros_control.launching import publish_unless_shut_down, strip_ros_args


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robotiq_2f_simulator", description=__doc__.splitlines()[0])
    p.add_argument("--no-ros", action="store_true", help="run without a ROS master")
    p.add_argument("--transport", choices=("tcp", "rtu"), default="tcp")
    p.add_argument("--port", type=int, default=502, help="TCP port on 127.0.0.1 (0 = free)")
    p.add_argument("--device", default="", help="serial device to serve on (rtu)")
    p.add_argument("--link", default="", help="symlink to the client end of the null-modem (rtu)")
    p.add_argument("--baudrate", type=int, default=115200)
    p.add_argument("--unit", type=int, default=0, help="Modbus unit id answered (0 = any)")
    p.add_argument("--activation-time", type=float, default=ACTIVATION_TIME_S, help="[s]")
    p.add_argument("--travel-time-slow", type=float, default=TRAVEL_TIME_SLOW_S, help="full stroke at rSP 0 [s]")
    p.add_argument("--travel-time-fast", type=float, default=TRAVEL_TIME_FAST_S,
                   help="full stroke at rSP 255 [s]")
    p.add_argument("--object-at", type=float, default=None,
                   help="finger position of an object between the fingers [counts]")
    return p


STATUS_CHANGE_POLL_S = 0.005   # [s] how often the status is checked for a change of the gripper's state


def _publish_status(model: GripperModel, rate_hz: float) -> None:
    """``~status`` at ``rate_hz`` and within ``STATUS_CHANGE_POLL_S`` of every change of gACT, gSTA, gPR,
    gOBJ or gFLT: a world fed by this topic must learn of a grasp or a release no later than the host's
    driver (which polls at up to 100 Hz and moves the robot on it); at 20 Hz alone it learnt up to 50 ms
    later and attached the peg to a tool already lifting."""
    import dataclasses
    import time

    import rospy

    from etasl_ros_control.msg import Robotiq2FGripper_robot_input
    pub = rospy.Publisher("~status", Robotiq2FGripper_robot_input, queue_size=5, latch=True)  # a late world gets the state
    period_s = 1.0 / rate_hz
    last_key, last_pub = None, -math.inf
    while not rospy.is_shutdown():
        st = model.status()
        key = (st.gACT, st.gSTA, st.gPR, st.gOBJ, st.gFLT)
        now = time.monotonic()
        if key != last_key or now - last_pub >= period_s:
            if not publish_unless_shut_down(pub, Robotiq2FGripper_robot_input(**dataclasses.asdict(st))):
                return
            last_key, last_pub = key, now
        time.sleep(min(STATUS_CHANGE_POLL_S, period_s))


def main(argv: Optional[list] = None) -> None:
    """Serve until SIGINT/SIGTERM (or ROS shutdown)."""
    if argv is None:
        argv = sys.argv[1:]
    argv = strip_ros_args(argv)
    args = _parser().parse_args(argv)
    obj = {"at": args.object_at}
    model = GripperModel(args.activation_time, args.travel_time_slow, args.travel_time_fast,
                         object_at=lambda: obj["at"])
    sim = RobotiqSimulator(model, unit=args.unit)
    modem: Optional[PtyNullModem] = None
    done = threading.Event()
    if args.no_ros:
        signal.signal(signal.SIGINT, lambda *_: done.set())
        signal.signal(signal.SIGTERM, lambda *_: done.set())
    else:
        import rospy
        from std_msgs.msg import Bool, Float64
        rospy.init_node("robotiq_2f_simulator", disable_signals=False)

        def on_object(msg) -> None:
            v = float(msg.data)
            obj["at"] = None if (math.isnan(v) or v < 0) else min(v, 255.0)

        def on_mute(msg) -> None:
            sim.mute = bool(msg.data)

        rospy.Subscriber("~object_position", Float64, on_object, queue_size=1)
        rospy.Subscriber("~mute", Bool, on_mute, queue_size=1)
        rospy.on_shutdown(done.set)
        rate = float(rospy.get_param("~status_rate", 20.0))
        if rate > 0:
            threading.Thread(target=_publish_status, args=(model, rate), daemon=True).start()
    try:
        if args.transport == "tcp":
            port = sim.start_tcp(args.port)
            ready = f"READY tcp {port}"
        else:
            device = args.device
            client_end = ""
            if not device:
                modem = PtyNullModem()
                device, client_end = modem.ends
                if args.link:
                    if os.path.lexists(args.link):
                        os.unlink(args.link)
                    os.symlink(client_end, args.link)
                    client_end = args.link
            sim.start_rtu(device, args.baudrate)
            ready = f"READY rtu {client_end or device}"
        print(ready, flush=True)
        while not done.wait(0.2):
            pass
    finally:
        sim.stop()
        if modem is not None:
            modem.close()
            if args.link and os.path.islink(args.link):
                os.unlink(args.link)
