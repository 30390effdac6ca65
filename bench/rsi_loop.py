#!/usr/bin/env python3
"""Full control loop against the RSI simulator (another process), in real time.

Starts its own roscore (free port), the RSI simulator process (robot side,
velocity mode, 4 ms), and the control node with ``~hardware: kuka_rsi`` running
a JointStateController and the EtaslController on the demo task (9 rows per
group; the tool circles for 4 s, then a monitor switches to hold, and the
bench re-activates the circle every 5 s so the robot keeps moving).

A reply is *late* when it is sent after the robot's next datagram is due (4 ms
after the one it answers); counted by the host (cycle start = datagram
receipt) and, as late or missing replies, by the simulated robot.
Reply latency = cycle start as the control loop sees it (datagram receipt, or
the driver's I/O child handing it over) .. command written; the I/O child
adds one local socket hop and sends a braking step itself if the command
misses its deadline (counted in late_commands_io_child). Last line: JSON with
cycles, late_replies, reply_p50_ms, reply_p99_ms, reply_max_ms, cycle_p99_ms.

Usage: bench/rsi_loop.py [--cycles N]   (default 100000 = 400 s)
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from switch import JOINTS, REPO, Stack, free_port  # noqa: E402


def udp_port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=100000)
    ap.add_argument("--io", choices=("process", "inline"), default="process",
                    help="RSI socket I/O in the driver's child process (default) or in the control loop")
    ap.add_argument("--cpu", default="last",
                    help="CPU shared by the driver's I/O child and the simulator (as smach_peg.launch with sim; -1: none)")
    ap.add_argument("--switch-interval", type=float, default=None,
                    help="control node ~switch_interval [s] (GIL hand-over to its loop thread)")
    ap.add_argument("--wait-spin", type=float, default=None,
                    help="~rsi/io_wait_spin [s]: the control loop polls for the state this long before it is due")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="rsi_bench_")
    stack = Stack(tmp)
    sim = None
    try:
        import rospy
        from std_srvs.srv import Trigger

        from etasl_ros_control.hardware.rsi_simulator import SimulatorProcess
        from etasl_ros_control.srv import Command
        port = free_port(socket.SOCK_DGRAM)
        with open(os.path.join(REPO, "urdf", "kr6r900sixx.urdf")) as fh:
            stack.set("/robot_description", fh.read())
        stack.set("/use_sim_time", False)
        stack.set("/jsc", {"type": "joint_state_controller/JointStateController", "publish_rate": 50.0})
        stack.set("/etasl", {"type": "etasl_ros_control/EtaslController", "joints": JOINTS,
                             "task_specification": os.path.join(REPO, "config/tasks/demo_frame_target.py"),
                             "output_decimation": 5})
        stack.set("/etasl_control_node/hardware", "kuka_rsi")
        stack.set("/etasl_control_node/rsi", {"bind_host": "127.0.0.1", "bind_port": port, "mode": "velocity",
                                              "io_process": args.io == "process", "io_cpu": args.cpu,
                                              **({} if args.wait_spin is None else {"io_wait_spin": args.wait_spin})})
        stack.set("/etasl_control_node/controllers", ["jsc", "etasl"])
        if args.switch_interval is not None:
            stack.set("/etasl_control_node/switch_interval", args.switch_interval)
        stack.start("rosrun", "etasl_ros_control", "etasl_control_node")
        # the robot starts once the host's RSI socket is bound (it would stop after 100 missed replies)
        deadline = time.monotonic() + 30
        while udp_port_free(port):
            if time.monotonic() > deadline:
                raise RuntimeError("control node did not bind the RSI port:\n" + stack.log_tail())
            time.sleep(0.02)
        sim = SimulatorProcess(("127.0.0.1", port), mode="velocity", extra_args=["--cpu", args.cpu])
        try:   # the robot controller is a real-time system: give the simulated one SCHED_FIFO too
            os.sched_setscheduler(sim.proc.pid, os.SCHED_FIFO, os.sched_param(40))
            sim_policy = "SCHED_FIFO 40"
        except (OSError, AttributeError) as e:
            sim_policy = f"normal ({e})"
        rospy.init_node("rsi_bench", anonymous=True, disable_signals=True)
        try:
            rospy.wait_for_service("/etasl/activate_cmd", timeout=40)
        except rospy.ROSException:
            raise RuntimeError("control node did not come up:\n" + stack.log_tail()) from None
        report = rospy.ServiceProxy("/etasl_control_node/report", Trigger, persistent=True)
        act = rospy.ServiceProxy("/etasl/activate_cmd", Command, persistent=True)

        def rep() -> dict:
            return json.loads(report().message)
        deadline = time.monotonic() + 30
        while rep()["controllers"].get("etasl") != "running":
            if time.monotonic() > deadline:
                raise RuntimeError(f"etasl controller did not start: {rep()['controllers']}")
            time.sleep(0.05)
        time.sleep(2.5)                    # past the node's start-up (GC freeze at 2 s)
        rospy.ServiceProxy("/etasl_control_node/reset_stats", Trigger)()
        r0 = rep()
        s0 = sim.stats()
        assert act("+global.circle").ok
        last_act = time.monotonic()
        target = r0["cycles"] + args.cycles
        t_start = time.monotonic()
        while True:
            r = rep()
            if r["cycles"] >= target or time.monotonic() - t_start > args.cycles * 0.004 * 1.5 + 10:
                break
            if time.monotonic() - last_act > 5.0:
                act("-global.hold +global.circle")
                last_act = time.monotonic()
            time.sleep(0.25)
        r1 = rep()
        s1 = sim.stats()
    finally:
        stack.close()
        if sim is not None:
            sim.close()
    cycles = int(r1["cycles"] - r0["cycles"])
    host_late = int(r1["missed_cycles"] - r0["missed_cycles"])
    robot_late = int((s1["late_replies"] + s1["missing_replies"]) - (s0["late_replies"] + s0["missing_replies"]))
    window_ok = r1.get("stats_window", 0) >= cycles
    hc0, hc1 = r0.get("hw_counters", {}), r1.get("hw_counters", {})
    # with the driver's I/O child (io_process, its default) a controller late for the reply
    # deadline gets a braking step sent for it: count those as late too
    late_cmds = int(hc1.get("late_commands", 0) - hc0.get("late_commands", 0))
    out = {
        "cycles": cycles, "late_replies": max(host_late, robot_late, late_cmds), "late_replies_host": host_late,
        "late_commands_io_child": late_cmds,
        "late_or_missing_robot": robot_late,
        "reply_p50_ms": r1["latency_p50_ms"], "reply_p99_ms": r1["latency_p99_ms"], "reply_max_ms": r1["latency_max_ms"],
        "cycle_p50_ms": r1["compute_p50_ms"], "cycle_p99_ms": r1["compute_p99_ms"], "cycle_max_ms": r1["compute_max_ms"],
        "saturation_events": int(r1["saturation_events"]), "rsi_stopped": s1.get("stopped"),
        "rsi_stop_reason": s1.get("stop_reason"), "controller": r1["controllers"],
        "etasl_events": r1["controller_stats"]["etasl"]["events"],
        "max_cmd_acceleration": s1.get("max_cmd_acceleration"),
        "hw_counters": r1.get("hw_counters"), "simulator_policy": sim_policy,
        "robot_counters": {k: s1.get(k) for k in ("cycles", "sent", "replies_ok", "late_replies", "missing_replies",
                                                  "bad_replies", "duplicate_replies")},
        "note": "" if window_ok else "latency percentiles over the node's last 131072 cycles (incl. start-up)",
    }
    print(f"{'cycles':<28}{cycles}")
    print(f"{'late replies (host/robot)':<28}{host_late} / {robot_late}")
    print(f"{'reply latency p50/p99/max':<28}{out['reply_p50_ms']:.3f} / {out['reply_p99_ms']:.3f} / "
          f"{out['reply_max_ms']:.3f} ms")
    print(f"{'cycle compute p50/p99/max':<28}{out['cycle_p50_ms']:.3f} / {out['cycle_p99_ms']:.3f} / "
          f"{out['cycle_max_ms']:.3f} ms")
    print(f"{'saturation events':<28}{out['saturation_events']}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
