"""``kuka_rsi_simulator``: the robot side of KUKA RSI as a node or a plain process.

Plays a KR C4 at 4 ms against the host's RSI socket (see
``hardware/rsi_simulator.py``). Publishes nothing. As a ROS node the robot runs in
a child process of its own (``--no-ros --control-stdio``), so no rospy thread shares
its interpreter lock.

:ROS Topics:
    ~joint_states (sensor_msgs/JointState, with ``~joint_states_rate`` > 0): the robot's own
        measured axis positions (what the robot did, not what the host was told), e.g. to move a
        simulated world that runs outside the host's launch.

:ROS Services:
    ~stats (std_srvs/Trigger): the robot's counters as JSON in ``message``
        (``replies_ok``, ``late_replies``, ``missing_replies``, ``host_missed``,
        ``overruns``, ``freezes``, ``frozen_us``, ``credited_us``, ``late_wall_clock``,
        ``freeze_credited_cycles``, ``host_late_not_explained_by_freeze``, ``dropped``, ...,
        ``late_or_missing``; the robot's judgement of its executed motion ``limit_violations``,
        ``limit_violations_by_cause`` {command, missing_reply}, ``..._by_joint``, ``..._by_kind``;
        and ``freeze_credit``, ``freeze_credit_reason``, ``rt_policies``: see
        ``hardware/rsi_simulator.py`` and ``hardware/rt_audit.py``). After a ``~restart`` the counts
        cover every session of the node (``merge_session_counters``; ``sessions``: how many).
    ~pause (std_srvs/Trigger): the robot stops sending (its RSI program stops, as a KR C4 whose
        controller dies or whose cable is pulled): the host sees silence and declares the robot lost.
    ~restart (std_srvs/Trigger): a new RSI session (RSI_OFF/RSI_ON: a new start pose, the robot's
        IPOC clock runs on) at the pose where the robot stands, as a KR C4 restarted: ``bench/faults.py --pairs`` (``rsi_robot_restart`` in a whole launch).

:ROS Parameters (private):
    ~host (str, "127.0.0.1"): host RSI address.
    ~port (int, 49152): host RSI port.
    ~bind_host (str, "127.0.0.1"), ~bind_port (int, 0): robot socket.
    ~mode (str, "velocity"): "velocity" or "position": the format the robot sends and expects
        (a host of the other mode cannot connect: ``bench/faults.py`` ``rsi_wrong_mode``).
    ~ipoc_step (int, 4): IPOC advance per 4 ms cycle [ticks]: 4 as a KR C4 in IPO mode, 1 as
        kuka_experimental's simulator, 12 as other controllers (the host learns it).
    ~start_deg (list of 6 float, [0, -90, 90, 0, 90, 0]): start pose [deg].
    ~servo_tau (float, 0.0): servo lag [s].
    ~max_late (int, 100): late/missing replies that stop RSI.
    ~realtime (bool, true): SCHED_FIFO 60 for the robot thread. ~cpu (int or "last", -1): pin it.
    ~joint_limits_file (str, package ``config/joint_limits.yaml``): the limits the robot judges
        its executed motion by (``limit_violations``); '' = the package file.
    ~audit_period (float, s, 5.0): how often the node re-reads the real-time policies of the
        robot thread and the host's RSI I/O (``hardware/rt_audit.py``); the freeze credit is
        on only while they allow it (also checked once before the first cycle).
    ~shared_cpu (bool, false): the host's RSI I/O runs on that same CPU, so the
        simulator's own freezes froze the host too and their time is given back, while
        the priority audit allows it (``hardware/rsi_simulator.py``); ``smach_peg.launch``
        sets it with ``rsi_cpu``.
    ~joint_states_rate (float, Hz, 0 = off), ~joint_names (list of 6 str, joint_a1..joint_a6): ~joint_states.
    ~drop_rate, ~delay_ms, ~delay_rate, ~burst_length, ~burst_period,
    ~duplicate_rate, ~reorder_rate, ~garbage_rate (fault injection), ~seed (int, 0).

Without ROS: ``kuka_rsi_simulator --no-ros --host 127.0.0.1 --port 49152 ...``
(same names as options); ``--duration`` stops after that many seconds and
prints the final stats as one JSON line; ``--control-stdio`` takes JSON
commands (``["stats"]``, ``["counters"]``, ``["pause"]``, ``["restart", start_deg|null]``, ``["inject", kind, value]``,
``["stop"]``) on stdin and answers each with a JSON line of stats;
``--realtime`` (ROS: ``~realtime``, default true) asks for SCHED_FIFO priority (benches: the simulated
controller should not be the one that is late). ``--cpu`` (ROS: ``~cpu``, default -1) pins the robot
thread to a CPU (an index or ``last``); ``smach_peg.launch`` puts it on the same CPU as the driver's I/O
process, so a stall of that (virtual) CPU freezes robot and host together and the simulator, which
keeps its time still while it is itself frozen, does not count the host late for them.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Sequence

from ..exceptions import EtaslError
from ..kr6 import KR6_JOINTS, KR6_LIMITS_FILE
from ..hardware.rsi_sim_process import SimulatorProcess, StdioControl
from ..hardware.rsi_simulator import ROBOT_RT_REQUEST as RT_REQUEST, STOCK_START_DEG, Faults, RsiSimulator


_FAULTS = {"drop_rate": float, "delay_ms": float, "delay_rate": float, "burst_length": int,
           "burst_period": int, "duplicate_rate": float, "reorder_rate": float, "garbage_rate": float,
           "seed": int}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="kuka_rsi_simulator", description=__doc__.split("\n")[0])
    p.add_argument("--no-ros", action="store_true", help="run as a plain process (no rospy)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=49152)
    p.add_argument("--bind-host", default="127.0.0.1")
    p.add_argument("--bind-port", type=int, default=0)
    p.add_argument("--mode", default="velocity", choices=("velocity", "position"),
                   help="datagram format the robot sends and expects")
    p.add_argument("--ipoc-step", type=int, default=4,
                   help="IPOC advance per cycle [ticks] (4: KR C4 IPO mode; 1: kuka_experimental's simulator)")
    p.add_argument("--start-deg", default=",".join(str(x) for x in STOCK_START_DEG),
                   help="six comma-separated angles [deg]")
    p.add_argument("--servo-tau", type=float, default=0.0)
    p.add_argument("--max-late", type=int, default=100)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--trace", type=int, default=0, help="keep the last N replies in the stats")
    p.add_argument("--control-stdio", action="store_true")
    p.add_argument("--cpu", default="-1", help="pin the robot thread to this CPU (index, -1 or 'last')")
    p.add_argument("--shared-cpu", action="store_true",
                   help="the host's RSI I/O is pinned to the same CPU: give the host the time of our own freezes")
    p.add_argument("--realtime", action="store_true",
                   help="run with SCHED_FIFO priority when allowed (it plays a real-time controller)")
    p.add_argument("--joint-limits-file", default="",
                   help="joint_limits YAML the robot judges its executed motion by (default: the package's)")
    for k, t in _FAULTS.items():
        p.add_argument("--" + k.replace("_", "-"), type=t, default=getattr(Faults(), k))
    return p


def _start(text: str | Sequence[float]) -> list[float]:
    vals = [float(x) for x in (text.split(",") if isinstance(text, str) else text)]
    if len(vals) != 6:
        raise SystemExit(f"start_deg needs 6 values, got {vals}")
    return vals


def _realtime(realtime: bool, cpu="-1") -> None:
    """SCHED_FIFO 60 and locked memory (``realtime``), and the CPU pin, for the calling thread."""
    from ..control.realtime import parse_cpu, realtime_thread
    try:
        cpu_index, cpu_error = parse_cpu(cpu), ""
    except ValueError as e:
        cpu_index, cpu_error = -1, str(e)
    errors = realtime_thread(RT_REQUEST[1] if realtime else 0, cpu_index, lock=realtime)
    errors["pin"] = errors["pin"] or cpu_error
    for step, what in (("fifo", "no real-time priority"), ("lock", "memory not locked"),
                       ("pin", f"not pinned to cpu {cpu}")):
        if errors[step]:
            print(f"kuka_rsi_simulator: {what} ({errors[step]})", file=sys.stderr)


def _limits(path: str):
    """KR6 joint limits from a joint_limits YAML (default: the package's)."""
    from ..limits import JointLimitsArrays, load_joint_limits
    path = path or KR6_LIMITS_FILE
    return JointLimitsArrays.from_limits(load_joint_limits(KR6_JOINTS, path))


def _run(cfg: dict, control=None, duration: float | None = None) -> dict:
    """Run a simulator from ``cfg`` until ``duration`` or a stop on ``control``."""
    sim = RsiSimulator((cfg["host"], cfg["port"]), mode=cfg["mode"], start_deg=_start(cfg["start_deg"]),
                       bind=(cfg["bind_host"], cfg["bind_port"]), servo_tau=cfg["servo_tau"],
                       max_late=cfg["max_late"], trace=cfg.get("trace", 0), shared_cpu=bool(cfg.get("shared_cpu")),
                       faults=Faults(**{k: cfg[k] for k in _FAULTS}),
                       limits=_limits(cfg.get("joint_limits_file", "")),
                       realtime_requested=RT_REQUEST if cfg.get("realtime") else None,
                       ipoc_step=int(cfg.get("ipoc_step", 4)))
    try:
        if control is not None:
            control.send({"address": list(sim.address)})
        return sim.run(duration, control=control)
    finally:
        sim.close()


def _main_no_ros(argv: Sequence[str]) -> None:
    """The plain process: options from ``argv``; stats on stdout at the end, or served on stdin/stdout."""
    a = _parser().parse_args(argv)
    cfg = {k: getattr(a, k) for k in ("host", "port", "bind_host", "bind_port", "mode", "ipoc_step",
                                       "start_deg", "servo_tau", "max_late", "trace", "shared_cpu", "realtime",
                                       "joint_limits_file", *_FAULTS)}
    _realtime(a.realtime, a.cpu)
    if a.control_stdio:
        import signal
        # Ctrl-C reaches the whole process group: the parent ends us ("stop" or EOF)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _run(cfg, StdioControl(), a.duration)
    else:
        print(json.dumps(_run(cfg, None, a.duration)), flush=True)


def _start_child(rospy) -> tuple[SimulatorProcess, dict]:
    """The simulated robot as a child process (``--no-ros --control-stdio``) from the private parameters."""
    d = _parser().parse_args([])
    cfg = {k: rospy.get_param("~" + k, getattr(d, k)) for k in
           ("host", "port", "bind_host", "bind_port", "mode", "ipoc_step", "start_deg", "servo_tau", "max_late",
            "shared_cpu", *_FAULTS)}
    # The simulated KR C4 keeps its 4 ms in a process of its own: rospy's threads here
    # would share its GIL, and one holding it while preempted stalls the robot.
    extra = ["--bind-host", str(cfg["bind_host"]), "--cpu", str(rospy.get_param("~cpu", -1)),
             "--joint-limits-file", str(rospy.get_param("~joint_limits_file", "")),
             "--ipoc-step", str(int(cfg["ipoc_step"]))]
    if cfg["shared_cpu"]:
        extra.append("--shared-cpu")
    sim = SimulatorProcess((cfg["host"], int(cfg["port"])), mode=cfg["mode"],
                           faults={k: cfg[k] for k in _FAULTS}, start_deg=_start(cfg["start_deg"]),
                           bind_port=int(cfg["bind_port"]), servo_tau=float(cfg["servo_tau"]),
                           max_late=int(cfg["max_late"]), realtime=bool(rospy.get_param("~realtime", True)),
                           extra_args=extra)
    return sim, cfg


def _advertise_services(rospy, sim: SimulatorProcess, lock) -> None:
    """``~stats``, ``~pause``, ``~restart`` on the child, under ``lock``."""
    from std_srvs.srv import Trigger, TriggerResponse
    sessions: list[dict] = []          # counters of the sessions before a ~restart

    def counters(_req) -> TriggerResponse:
        try:
            with lock:
                return TriggerResponse(success=True, message=json.dumps(merge_session_counters(
                    [*sessions, sim.counters()])))
        except (EtaslError, OSError, ValueError) as e:
            return TriggerResponse(success=False, message=f"simulator not answering: {e}")

    def pause(_req) -> TriggerResponse:
        try:
            with lock:
                sim.pause()
            rospy.logwarn("kuka_rsi_simulator: paused (RSI stopped: no more datagrams)")
            return TriggerResponse(success=True, message="paused")
        except (EtaslError, OSError, ValueError) as e:
            return TriggerResponse(success=False, message=f"simulator not answering: {e}")

    def restart(_req) -> TriggerResponse:
        try:
            with lock:
                sessions.append(sim.counters())
                sim.restart(None)
            rospy.logwarn("kuka_rsi_simulator: restarted (session %d, a new start pose where the robot stands)",
                          len(sessions) + 1)
            return TriggerResponse(success=True, message=f"session {len(sessions) + 1}")
        except (EtaslError, OSError, ValueError) as e:
            return TriggerResponse(success=False, message=f"simulator not answering: {e}")
    rospy.Service("~stats", Trigger, counters)
    rospy.Service("~pause", Trigger, pause)
    rospy.Service("~restart", Trigger, restart)


def _audit_loop(rospy, sim: SimulatorProcess, lock, stop, audit_period_s: float) -> None:
    """Re-read the real-time policies every ``audit_period_s`` (at least 0.5 s) until ``stop``; log changes."""
    last = None
    while not stop.is_set():
        try:
            with lock:
                a = sim.audit_freeze_credit()
            if a["reason"] != last:
                (rospy.loginfo if a["ok"] else rospy.logwarn)(
                    "kuka_rsi_simulator: freeze credit %s: %s", "on" if a["ok"] else "off", a["reason"])
                last = a["reason"]
        except (EtaslError, OSError, ValueError) as e:
            rospy.logwarn_throttle(30, f"kuka_rsi_simulator: priority audit failed: {e}")
        if stop.wait(max(audit_period_s, 0.5)):
            return


def main(argv: Sequence[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--no-ros" in argv:
        _main_no_ros(argv)
        return
    import threading

    import rospy
    rospy.init_node("kuka_rsi_simulator")
    sim, cfg = _start_child(rospy)
    lock = threading.Lock()
    _advertise_services(rospy, sim, lock)
    rate = float(rospy.get_param("~joint_states_rate", 0.0))
    if rate > 0:
        threading.Thread(target=_publish_joint_states, daemon=True,
                         args=(sim, lock, rate, rospy.get_param("~joint_names", list(KR6_JOINTS)))
                         ).start()
    rospy.loginfo("kuka_rsi_simulator: %s mode, sending to %s:%s", cfg["mode"], cfg["host"], cfg["port"])
    audit_period = float(rospy.get_param("~audit_period", 5.0))
    stop = threading.Event()
    threading.Thread(target=_audit_loop, args=(rospy, sim, lock, stop, audit_period), daemon=True).start()
    rospy.spin()
    stop.set()
    with lock:
        result = sim.close()
    rospy.loginfo("kuka_rsi_simulator: %s", json.dumps(result))


_NOT_SUMMED = ("ipoc", "sessions")


def merge_session_counters(sessions: Sequence[dict]) -> dict:
    """The counters of every RSI session of one robot (``~restart`` starts a new one, which starts its
    counters and its motion judge from 0): integer counters and the ``limit_violations*`` maps summed
    (null in any session: null), everything else (flags, ``ipoc``, the freeze credit, policies) from the
    last; ``sessions``: how many."""
    if not sessions:
        return {}
    last = sessions[-1]
    out = dict(last, sessions=len(sessions))
    for k, v in last.items():
        vals = [s.get(k) for s in sessions]
        if k in _NOT_SUMMED or isinstance(v, bool) or not (isinstance(v, int) or (isinstance(v, dict) and k.startswith("limit_violations"))):
            continue
        if any(x is None for x in vals):
            out[k] = None
        elif isinstance(v, int):
            out[k] = sum(int(x) for x in vals if isinstance(x, (int, float)) and not isinstance(x, bool))
        else:
            keys = {kk for x in vals if isinstance(x, dict) for kk in x}
            out[k] = {kk: sum(int(x.get(kk) or 0) for x in vals if isinstance(x, dict)) for kk in sorted(keys)}
    return out


def _publish_joint_states(sim: SimulatorProcess, lock, rate_hz: float, names: Sequence[str]) -> None:
    """``~joint_states`` at ``rate_hz`` (ROS wall rate) from the child's measured positions."""
    import rospy
    from sensor_msgs.msg import JointState
    pub = rospy.Publisher("~joint_states", JointState, queue_size=5)
    msg = JointState(name=list(names))
    r = rospy.Rate(rate_hz)
    while not rospy.is_shutdown():
        try:
            with lock:
                q = sim.position()
            msg.header.stamp = rospy.Time.now()
            msg.position = q
            pub.publish(msg)
        except (EtaslError, OSError, ValueError) as e:    # the child is gone: say so, keep serving
            rospy.logwarn_throttle(5.0, f"kuka_rsi_simulator: no position from the robot: {e}")
        except rospy.ROSException:
            return
        try:
            r.sleep()
        except rospy.ROSInterruptException:
            return


if __name__ == "__main__":
    main()
