"""etasl_control_node: hardware + controller manager + real-time loop in one process.

:ROS Parameters:
    ``~hardware`` (str, default ``integrator``): ``integrator`` or ``kuka_rsi``.
    ``~joints`` (list[str] or ``'a,b,c'``; default: the movable joints of ``/robot_description``
        from ``~base_link`` to ``~tool_link``, in chain order; joint_a1..joint_a6 without a URDF):
        hardware joint order.
    ``~tool_link`` (str, default: ``tool0`` if the URDF has it, else its leaf link with the most movable joints),
        ``~base_link`` (str, default: the URDF root): the chain the default ``~joints`` come from.
    ``~period`` (float, [s], default 0.004): cycle.
    ``~realtime`` (bool, default true): integrator paced in wall time; false = free-running
        (then set ``/use_sim_time`` true: the node publishes ``/clock``).
    ``~lag_tau`` (float, [s], default 0), ``~delay_cycles`` (int, default 0): integrator servo model.
    ``~initial_position`` (list[float] or ``'a,b,c'``, [rad], default KR6 home (0,-90,90,0,90,0) deg
        for 6 joints, else zeros): integrator start pose.
    ``~joint_limits_file`` (str): ros_control joint_limits YAML; default: the ``joint_limits``
        parameter namespace if set, else the package's ``config/joint_limits.yaml``.
        ``/robot_description`` (URDF) is the fallback for missing values; ``urdf`` reads the URDF only.
    ``~default_max_acceleration`` (float, [rad/s^2], default 10.0): acceleration limit of every joint
        that has none after YAML and URDF (a URDF carries none); a WARN names those joints.
    ``~rsi`` (dict): KukaRsiHW keyword arguments (bind_host, bind_port, robot_host, mode,
        auto_reconnect, timeout, io_process, io_cpu, ...; see ``hardware/kuka_rsi/rsi_hw.py``).
    ``~controllers`` (list[str], default []): controllers loaded and started at start-up
        (as a ``spawner`` would; started once the hardware delivers its first cycle).
    ``~switch_interval`` (float, [s], default 0.0002): ``sys.setswitchinterval`` (how long a
        thread waiting for the GIL waits before it asks for it).
    ``~lock_memory`` (bool, default true): ``mlockall`` when paced in wall time (no page faults in the loop).
    ``~rt_priority`` (int, default 30 for paced hardware, 0 free-running): SCHED_FIFO priority
        of the loop thread; the outbox worker (all publishing and logging of the loop) gets it - 5,
        every other thread of the process it - 10 (0 = off; needs CAP_SYS_NICE, else a warning).
        Loading a controller runs under SCHED_OTHER. What was obtained is ``rt_policies`` in ``~report``.
    ``~avoid_io_cpu`` (bool, default true): with ``~rsi/io_cpu`` set and the I/O child spinning,
        every thread of this process stays off that CPU (``realtime.keep_process_off_cpu``).
    ``~rt_all_threads`` (bool, default true): false leaves every thread but the loop's at
        SCHED_OTHER (for measuring what the GIL costs then: ``bench/rsi_loop.py --rt-all-threads 0``).
    ``~phase_stats`` (bool, default false): time read / update / limits / write per cycle
        (``phases`` in ``~report``; for finding where a cycle's time goes).
    ``~wait_warn_period`` (float, [s] wall, default 5): while the robot has not sent its first
        datagram, a WARN every this often naming the address waited on.
    ``~report_file`` (str): JSON run report written at shutdown.
    ``/use_sim_time`` (bool): the loop owns ROS time and publishes ``/clock``.

:ROS Services:
    ``/controller_manager/*`` (see controller_manager_ros), ``~stop`` (std_srvs/Trigger:
    every joint brakes to a standstill within acceleration limits and holds),
    ``~resume`` (Trigger: releases the hold, and starts again the controllers a hardware fault
    aborted once the hardware runs again), ``~restart_hardware`` (Trigger: re-arms the hardware
    after a fault: the next valid RSI datagram latches a new session; controllers stay stopped),
    ``~report`` (Trigger: the run report as JSON in ``message``), ``~reset_stats`` (Trigger:
    restart the cycle timing statistics, e.g. after warm-up).

:ROS Topics:
    ``/clock`` (sim time), ``/diagnostics`` (1 Hz, wall time; hardware level ERROR on a fault,
    WARN while waiting for the robot), ``~hardware_state`` (std_msgs/String, latched, on change):
    ``running``, ``waiting for robot: no RSI datagram on <host>:<port>[ from <robot_host>:<robot_port or *>][ (N datagrams from other senders dropped: ...)]``, ``error: <reason>``.

Hardware loss (no RSI datagram for ``~rsi/timeout``): every running controller aborts with
``error: hardware: <reason>`` on its ``e_event`` (every other loaded one, e.g. aborted before by a stale
input, gets ``hardware: lost: <reason>``), rosout ERROR, /diagnostics ERROR. On recovery
(``~rsi/auto_reconnect``, or ``~restart_hardware``) ``hardware: reconnected`` is published on
``e_event`` and logged; the controllers stay stopped until started (switch_controller, ``~resume``).

Real time: the loop thread makes no ROS or logging call; publishing (joint states, outputs,
events, groups) and logging go through ``control.outbox.Outbox``, whose worker runs after each
cycle's reply is written. A free-running loop (``~realtime`` false, sim time) has no deadline
and publishes in its own cycle, so every publication keeps its place in ROS time.
"""
from __future__ import annotations

import gc
import json
import os
import logging
import sys
import threading
import time as _time

import rospy

from ..control.control_loop import ControlLoop
from ..control.controller_base import ABORTED, ControllerEnv
from ..control.controller_manager import STRICT, ControllerManager
from ..control.controller_manager_ros import ControllerManagerRos, ros_param_source
from ..control.outbox import Outbox
from ..kinematics.chain import chain_joints, parse_name_list
from ..limits import DEFAULT_MAX_ACCELERATION, JointLimitsArrays, load_joint_limits
from ..control.realtime import GcPauses, fifo_for_process, keep_process_off_cpu, lock_memory, normal_priority, \
    policy_entry
from ..exceptions import EtaslError
from ..jsonfile import write_json
from ..kr6 import KR6_JOINTS, KR6_LIMITS_FILE



def _limits(joints: list[str], urdf: str | None) -> JointLimitsArrays:
    path = rospy.get_param("~joint_limits_file", "")
    kw = dict(urdf_xml=urdf, warn=rospy.logwarn,
              default_max_acceleration=rospy.get_param("~default_max_acceleration", DEFAULT_MAX_ACCELERATION))
    if path == "urdf":
        if not urdf:
            raise EtaslError("~joint_limits_file 'urdf' needs /robot_description")
        return JointLimitsArrays.from_limits(load_joint_limits(joints, **kw))
    data = None
    if not path:
        data = rospy.get_param("joint_limits", None)
        if data is None:
            path = KR6_LIMITS_FILE
    if data is not None:
        lim = load_joint_limits(joints, data={"joint_limits": data}, **kw)
    else:
        lim = load_joint_limits(joints, yaml_path=path, **kw)
    return JointLimitsArrays.from_limits(lim)


def _joints(urdf: str | None) -> list[str]:
    """``~joints``, or the chain ``~base_link`` .. ``~tool_link`` of the URDF (KR6 names without one)."""
    raw = rospy.get_param("~joints", None)
    if raw not in (None, "", []):
        joints = parse_name_list(raw, "~joints")
        if not joints:
            raise EtaslError(f"~joints must be a non-empty list of joint names, got {raw!r}")
        return joints
    if not urdf:
        return list(KR6_JOINTS)
    joints = chain_joints(urdf, rospy.get_param("~tool_link", "") or None, rospy.get_param("~base_link", "") or None)
    rospy.loginfo(f"etasl_control_node: joints from the URDF chain: {', '.join(joints)}")
    return joints


def _make_hw(kind: str, joints: list[str], limits: JointLimitsArrays, period: float):
    if kind == "integrator":
        from ..hardware.integrator import IntegratorHW
        init = rospy.get_param("~initial_position", None)
        if isinstance(init, str):
            try:
                init = [float(v) for v in init.strip().strip("[]").replace(",", " ").split()] or None
            except ValueError:
                raise EtaslError(f"~initial_position must be numbers [rad], got {init!r}") from None
        return IntegratorHW(joints, initial_position=init, period=period,
                            realtime=bool(rospy.get_param("~realtime", True)),
                            lag_tau=float(rospy.get_param("~lag_tau", 0.0)),
                            delay_cycles=int(rospy.get_param("~delay_cycles", 0)),
                            limits=limits)     # the simulated robot judges its executed motion
    if kind == "kuka_rsi":
        from ..hardware.kuka_rsi.rsi_hw import KukaRsiHW
        kw = dict(rospy.get_param("~rsi", {}))
        kw.setdefault("tune_python", False)      # the node tunes after start-up itself
        try:
            return KukaRsiHW(limits, joint_names=joints, period=period, **kw)
        except TypeError as e:
            raise EtaslError(f"~rsi: {e}") from None
    raise EtaslError(f"~hardware must be 'integrator' or 'kuka_rsi', got {kind!r}")


class ControlServices:
    """The node's Trigger services: ``~stop``, ``~resume``, ``~restart_hardware``, ``~report``, ``~reset_stats``.

    Args:
        node: the :class:`ControlNode` whose loop, manager and hardware they act on.
    """

    def __init__(self, node: "ControlNode") -> None:
        from std_srvs.srv import Trigger, TriggerResponse
        self.node = node
        self._resp = TriggerResponse
        self.services = [rospy.Service("~stop", Trigger, self.stop), rospy.Service("~resume", Trigger, self.resume),
                         rospy.Service("~restart_hardware", Trigger, self.restart_hardware),
                         rospy.Service("~report", Trigger, self.report),
                         rospy.Service("~reset_stats", Trigger, self.reset_stats)]

    def stop(self, req):
        node = self.node
        node.loop.hold = True
        for c in node.cm.controllers:
            if hasattr(c, "hold"):
                c.hold(True)
        return self._resp(success=True, message="braking to standstill, holding")

    def resume(self, req):
        node = self.node
        for c in node.cm.controllers:
            if hasattr(c, "hold"):
                c.hold(False)
        node.loop.hold = False
        lost = [c.name for c in node.cm.controllers
                if c.state == ABORTED and str(c.abort_reason).startswith("hardware:")]
        if not lost:
            return self._resp(success=True, message="resumed")
        if node.loop.hw_fault or not node.loop.hw_ready:
            return self._resp(
                success=False, message=f"hardware not running ({node.supervisor.state()}): {', '.join(lost)} stay "
                                       f"stopped; re-arm it with ~restart_hardware or wait for auto_reconnect")
        if not node.cm.switch_controller(lost, [], STRICT, timeout=5.0):
            return self._resp(success=False, message=f"restarting {lost} failed: {node.cm.last_error}")
        rospy.loginfo(f"~resume: restarted {', '.join(lost)} after the hardware fault")
        return self._resp(success=True, message=f"resumed; restarted {', '.join(lost)}")

    def restart_hardware(self, req):
        node = self.node
        hw = node.hw
        if not hasattr(hw, "restart"):
            return self._resp(success=False, message=f"{type(hw).__name__} has no restart")
        if not node.loop.hw_fault and not getattr(hw, "fault", ""):
            return self._resp(success=False, message=f"hardware is {node.supervisor.state()}: nothing to restart")
        node.loop.request_hw_restart()
        what = getattr(hw, "waiting_for", "the hardware")
        rospy.logwarn(f"~restart_hardware: re-armed; waiting for robot: {what}")
        return self._resp(success=True, message=f"re-armed: waiting for the robot ({what}); controllers "
                                                f"stay stopped until started (switch_controller or ~resume)")

    def report(self, req):
        # built and serialised by the outbox worker in the loop's idle time (not mid-cycle)
        return self._resp(success=True, message=self.node.outbox.call(lambda: json.dumps(self.node.report())))

    def reset_stats(self, req):
        self.node.loop.reset_stats()
        return self._resp(success=True, message="cycle statistics reset")


class HardwareSupervisor:
    """The node's supervisor thread (10 Hz, not real time): hardware events logged, ``~hardware_state`` on
    change, WARNs while waiting for the robot, ``/diagnostics`` at 1 Hz (built in the outbox worker).

    Args:
        node: the :class:`ControlNode` whose hardware and loop it watches.
    """

    def __init__(self, node: "ControlNode") -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import String
        self.node = node
        self._String = String
        self._diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=2)
        self._hw_pub = rospy.Publisher("~hardware_state", String, queue_size=1, latch=True)
        self._diag_cls = DiagnosticArray
        self._stop_evt = threading.Event()
        self.thread = threading.Thread(target=self._run, name="supervisor", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        self._stop_evt.set()

    def state(self) -> str:
        """``running``, ``waiting for robot: ...`` or ``error: ...`` (the ~hardware_state text)."""
        from ..control.diagnostics import hardware_level
        return hardware_level(self.node.report_light())[1]

    def _run(self) -> None:
        """10 Hz: hardware events and state (log, ~hardware_state), waiting WARNs, /diagnostics at 1 Hz."""
        from ..control.diagnostics import to_status_list
        warn_period = float(rospy.get_param("~wait_warn_period", 5.0))
        last_state = None
        next_warn = _time.monotonic() + min(warn_period, 2.0)
        next_diag = _time.monotonic() + 1.0
        t_wait = _time.monotonic()
        node = self.node
        log = {"info": rospy.loginfo, "warn": rospy.logwarn, "error": rospy.logerr}
        while not self._stop_evt.wait(0.1):
            try:
                if hasattr(node.hw, "pop_events"):
                    for _, level, text in node.hw.pop_events():
                        if level != "error":          # errors are logged by the loop (hardware: ...)
                            log.get(level, rospy.loginfo)(f"RSI: {text}")
                state = self.state()
                now = _time.monotonic()
                if state != last_state:
                    self._hw_pub.publish(self._String(data=state))
                    if state.startswith("waiting for robot") or state.startswith("connecting"):
                        t_wait = now
                    last_state = state
                if not node.loop.hw_ready and now >= next_warn and state.startswith("waiting for robot"):
                    what = getattr(node.hw, "waiting_for", "the hardware's first cycle")
                    rospy.logwarn(f"waiting for robot: {what} for {now - t_wait:.0f} s")
                    next_warn = now + warn_period
                if now >= next_diag:
                    next_diag = now + 1.0
                    node.outbox.call(self._publish_diagnostics, to_status_list)
            except Exception as e:  # noqa: BLE001 - supervision must not kill the node
                rospy.logwarn_throttle(10, f"supervisor: {e}")

    def _publish_diagnostics(self, to_status_list) -> None:
        """Build and publish /diagnostics (in the outbox worker: the loop's idle time)."""
        arr = self._diag_cls(status=to_status_list(self.node.report(), rospy.get_name()))
        arr.header.stamp = rospy.Time.from_sec(self.node.loop.time) if self.node.sim_time else rospy.Time.now()
        self._diag_pub.publish(arr)


class ControlNode:
    """Builds everything from parameters; ``spin()`` runs the loop in the calling thread.

    Its parts: :class:`ControlServices` (the Trigger services), :class:`HardwareSupervisor` (hardware
    state, diagnostics); real-time setup through :mod:`..control.realtime`.
    """

    def __init__(self) -> None:
        self._gc_pauses = GcPauses().install()
        period = float(rospy.get_param("~period", 0.004))
        if not (0 < period < 1):
            raise EtaslError(f"~period must be in (0, 1) s, got {period!r}")
        urdf = rospy.get_param("/robot_description", None) or rospy.get_param("robot_description", None)
        joints = _joints(urdf)
        self.limits = _limits(joints, urdf)
        self.hw = _make_hw(rospy.get_param("~hardware", "integrator"), joints, self.limits, period)
        self.sim_time = bool(rospy.get_param("/use_sim_time", False))
        self._clock_pub = None
        if self.sim_time:
            from rosgraph_msgs.msg import Clock
            self._clock_pub = rospy.Publisher("/clock", Clock, queue_size=1)
            self._clock_msg = Clock()
        elif not getattr(self.hw, "realtime", True):
            rospy.logwarn("free-running hardware without /use_sim_time: ROS time will not match the loop")
        self.outbox = Outbox(name="outbox")
        self.env = ControllerEnv(limits=self.limits, robot_description=urdf, ros=True, period=period,
                                 outbox=self.outbox)
        self.cm = ControllerManager(self.hw, ros_param_source, self.env)
        # without sim time ROS time is wall time: time.time, no ROS call in the cycle
        self.loop = ControlLoop(self.hw, self.cm, self.limits, sim_time=self.sim_time,
                                now=rospy.get_time if self.sim_time else _time.time,
                                publish_clock=self._publish_clock if self.sim_time else None,
                                outbox=self.outbox, phase_stats=bool(rospy.get_param("~phase_stats", False)))
        self.env.now = lambda: self.loop.time
        if hasattr(self.hw, "add_reconnect_callback"):
            self.hw.add_reconnect_callback(self.loop.enforcer.reset)
        self.cm.direct_switch = False        # switches only through the running loop
        self.cm_ros = ControllerManagerRos(self.cm)
        self.services = ControlServices(self)
        self.supervisor = HardwareSupervisor(self)
        self.rt_policies: dict = {}
        self._memory_locked: bool | None = None
        self._t_start = _time.monotonic()
        self._initial = list(rospy.get_param("~controllers", []))

    def _publish_clock(self, t: float) -> None:
        m = self._clock_msg
        secs = int(t)
        m.clock.secs = secs
        m.clock.nsecs = int((t - secs) * 1e9)
        self._clock_pub.publish(m)

    def report(self) -> dict:
        d = self.loop.report()
        d["rt_policies"] = self.rt_policies
        d["memory_locked"] = self._memory_locked
        d["switch_interval_s"] = sys.getswitchinterval()
        d["gc_pauses"] = self._gc_pauses.summary()
        d["cpus"] = sorted(os.sched_getaffinity(0))
        if hasattr(self.hw, "waiting_for"):
            d["hw_waiting_for"] = self.hw.waiting_for
            d["hw_rejected"] = int(getattr(self.hw, "rejected_datagrams", 0))
        peer = getattr(self.hw, "peer", None)
        if peer:
            d["hw_peer"] = f"{peer[0]}:{peer[1]}"
        return d

    def report_light(self) -> dict:
        """The hardware part of the report (cheap: no statistics)."""
        d = {"hw_ready": self.loop.hw_ready, "hw_fault": self.loop.hw_fault}
        if hasattr(self.hw, "status"):
            d["hw_status"] = str(self.hw.status)
        if hasattr(self.hw, "waiting_for"):
            d["hw_waiting_for"] = self.hw.waiting_for
            d["hw_rejected"] = int(getattr(self.hw, "rejected_datagrams", 0))
        return d

    # -- run ----------------------------------------------------------------------
    def _load_initial(self) -> list[str]:
        """Load ``~controllers`` before the robot connects (compiling a task takes a while)."""
        for n in self._initial:
            with normal_priority():
                self.cm.load_controller(n)       # a failure is logged by the manager
        gc.freeze()
        return [n for n in self._initial if self.cm.get(n) is not None]

    def _start_initial(self, names: list[str]) -> None:
        if names:
            self.cm.switch_controller(names, [], STRICT)     # a failure is logged by the manager

    def _realtime(self, prio: int) -> None:
        """SCHED_FIFO for every thread of the process (loop prio, outbox worker prio-5, the rest prio-10);
        what the kernel reports is kept in ``rt_policies`` and every refusal is logged."""
        worker = self.outbox.thread.native_id if self.outbox.thread is not None else None
        pol, errors = fifo_for_process(prio, worker, bool(rospy.get_param("~rt_all_threads", True)))
        pol.update(getattr(self.hw, "rt_policies", {}) or {})
        self.rt_policies = pol
        bad = [n for n, p in pol.items() if not p.get("ok")]
        if errors or bad:
            rospy.logwarn(f"~rt_priority {prio}: SCHED_FIFO not obtained for {', '.join(bad) or 'some threads'} "
                          f"({'; '.join(errors) or 'see rt_policies'}); running without it")

    def spin(self) -> None:
        io_cpu = getattr(self.hw, "io_cpu", -1)
        if io_cpu >= 0 and getattr(self.hw, "io_spin", False) and rospy.get_param("~avoid_io_cpu", True):
            err = keep_process_off_cpu(io_cpu)       # before any thread starts: they inherit it
            if err:
                rospy.logwarn(f"~avoid_io_cpu: could not keep off cpu {io_cpu} ({err})")
        paced = bool(getattr(self.hw, "realtime", True))
        if paced and rospy.get_param("~lock_memory", True):
            err = lock_memory()          # before the task compiles: its code gets locked as it is mapped
            self._memory_locked = not err
            if err:
                rospy.logwarn(f"~lock_memory: mlockall refused ({err}); pages may be paged out")
        names = self._load_initial()
        if not hasattr(self.hw, "waiting_for"):
            self.hw.init()                   # integrator: at once; RSI: the loop waits for the robot
        threading.Thread(target=self._start_initial, args=(names,), name="start_initial", daemon=True).start()
        sys.setswitchinterval(float(rospy.get_param("~switch_interval", 0.0002)))
        prio = int(rospy.get_param("~rt_priority", 30 if paced else 0))
        if prio > 0 and not paced:
            # a free-running loop never sleeps: under SCHED_FIFO it would starve the master and
            # every other node on its CPU
            rospy.logwarn(f"~rt_priority {prio} ignored: the loop is free-running (no wall-time pacing)")
            prio = 0
        if paced:
            # a free-running loop owns ROS time and has no deadline: it publishes in its own cycle
            # (as before), so publications keep their place in ROS time
            self.outbox.start()
        self.supervisor.start()       # before the priorities are set: it gets the other threads' one
        if prio > 0:
            self._realtime(prio)
        else:
            pol = {"control_loop": policy_entry(0, 0)}
            pol.update(getattr(self.hw, "rt_policies", {}) or {})
            self.rt_policies = pol
        if hasattr(self.hw, "waiting_for"):
            rospy.loginfo(f"waiting for robot: {self.hw.waiting_for} (hardware {type(self.hw).__name__})")
        frozen = False
        t_start = _time.monotonic()
        loop = self.loop
        try:
            while not rospy.is_shutdown():
                loop.step()
                if not frozen and loop.hw_ready and _time.monotonic() - t_start > 2.0:
                    gc.freeze()         # start-up objects leave the collector's scans (no collection here)
                    self._gc_pauses.reset()     # from here on the figure is the run's
                    frozen = True
                    if not self.rt_policies.get("rsi_io") and getattr(self.hw, "rt_policies", None):
                        self.rt_policies.update(self.hw.rt_policies)
        finally:
            self.shutdown()

    def shutdown(self) -> None:
        self.supervisor.stop()
        try:
            self.cm.stop_all(self.loop.time)
        except Exception:  # noqa: BLE001
            pass
        self.outbox.stop()
        path = rospy.get_param("~report_file", "")
        if path:
            write_json(path, self.report())
        try:
            self.hw.close()
        except Exception:  # noqa: BLE001
            pass


def main() -> None:
    rospy.init_node("etasl_control_node", disable_signals=False)
    from ..control.rosout_logging import forward_to_rosout
    forward_to_rosout()     # the package's log records (controllers, manager, loop via the outbox) on rosout and the console
    from ..control.rosout_logging import CompileStateParam
    rospy.set_param("~compiling", "")
    logging.getLogger("etasl_ros_control.qp.codegen").addHandler(CompileStateParam())   # ~compiling for the sequence
    try:
        node = ControlNode()
    except EtaslError as e:
        rospy.logfatal(f"etasl_control_node: {e}")
        sys.exit(2)
    try:
        node.spin()
    except EtaslError as e:
        rospy.logfatal(f"etasl_control_node: {e}")
        sys.exit(2)


if __name__ == "__main__":
    main()
