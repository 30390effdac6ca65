#!/usr/bin/env python3
"""Fault matrix: every single fault of the fault-hardening issue against the running stack.

Each fault runs against real processes: either a whole ``smach_peg.launch`` on its own ROS
master (the peg sequence, device simulators and drivers, run report), or the control node
(KUKA RSI driver, controller manager, eTaSL controller with the demo task) against the RSI
simulator on one shared ROS master that this process joins as a rospy node. The robot side
judges the motion: rows count only the limits the host's *commands* broke
(``robot_limit_violations``, the RSI simulator's or the integrator's ``command`` cause) and,
apart, those the robot executed because a reply was missing (``missing_reply_limit_violations``).

Prints one row per fault and, last, a JSON object (also written to ``results/bench-faults.json``)
``{"faults": [{name, handled, outcome, robot_stopped_within_limits, robot_limit_violations,
missing_reply_limit_violations, recovered, detail}, ...], ...}``. ``recovered`` is true when the
stack is back to normal operation by itself or through its documented recovery step, false when
it is not, null where no recovery is defined (the sequence aborts by design: a new run is the
operator's step).

Every entry also has ``sequence_outcome`` ("succeeded" | "aborted": the report's outcome as the world
judged it; null where no sequence runs), ``reason`` (null likewise) and, for runs with a sequence,
``inserted`` (the scene's count) and ``pegs_asked``. ``scene_stall`` / ``scene_error``: the scene
simulator freezes / stops itself mid-insert: aborted, naming the scene. ``cold_start``: an empty
codegen cache (``ETASL_CACHE_DIR`` at a fresh directory): compiled (with its time), succeeded, and a
second start loads the cache. ``rsi_ipoc_step_1`` / ``rsi_wrong_mode``: the launch (``sim:=false
connected:=false``) against a robot-side simulator started outside it with ``--ipoc-step 1`` (IPOC +1
per cycle: must succeed) / ``--mode position`` against the velocity-mode host (aborts naming the modes).

``--pairs`` (issue 27): faults two at a time. Each link fault (``rsi_burst``, ``rsi_robot_restart``,
``rsi_stray_datagrams``) with each device fault (``camera_jump``, ``netft_silent``, ``gripper_down``), 9 pairs,
both in one whole ``smach_peg.launch`` run on ``hardware:=kuka_rsi`` (the RSI simulator is the robot and the
judge): the device fault as its single row injects it (``fault:=``), the link fault by the launch (bursts) or
by a side process on the launch's master against the running stack (stray datagrams to the host's RSI port;
the robot's ``/kuka_rsi_simulator/pause`` and ``~restart``). Which fault decides the expected end, and why:
:func:`pair_plan`. Rows ``{name: "A+B", handled, outcome, sequence_outcome, reason, robot_stopped_within_limits,
robot_limit_violations, missing_reply_limit_violations, decided_by, expected_outcome, link_at, detail, ...}``
(robot counts over every RSI session of the robot) go to ``results/bench-faults-pairs.json`` with a summary
(``all_handled``, ``pairs_handled``, ``robot_limit_violations``, ...); ``--only``/``--skip`` take pair names;
``results/bench-faults.json`` keeps the single faults.

Usage: .venv/bin/python bench/faults.py [--only NAME,...] [--skip NAME,...] [--list] [--merge] [--pairs]
(run from a shell with the catkin workspace sourced: ``source .ws/devel/setup.bash``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional

ROOT = Path(__file__).resolve().parents[1]
try:  # the sourced workspace provides the package with its generated msg/srv
    import etasl_ros_control.srv  # noqa: F401
except ImportError:
    sys.path.insert(0, str(ROOT / "src"))

from etasl_ros_control.jsonfile import write_json  # noqa: E402
from etasl_ros_control.launching import (free_port, isolated_ros_env, run_launch, start_roscore,  # noqa: E402
                                         stop_process_group)

STILL = 1e-3          # [rad/s] at rest
NODE = "etasl_control_node"
CTRL = "etasl"
JOINTS = [f"joint_a{i}" for i in range(1, 7)]


def row(name: str, handled: bool, outcome: str, stopped: bool, command_viol: Optional[int],
        missing_viol: Optional[int], recovered: Optional[bool], detail: str,
        rep: Optional[dict] = None) -> dict[str, Any]:
    """One fault's entry; ``rep``: the run's report.json where a sequence ran (its outcome, reason and the
    scene's count go in ``sequence_outcome``, ``reason``, ``inserted``, ``pegs_asked``), else null."""
    r = {"name": name, "handled": bool(handled), "outcome": outcome, "robot_stopped_within_limits": bool(stopped),
         "robot_limit_violations": command_viol, "missing_reply_limit_violations": missing_viol,
         "recovered": recovered, "detail": detail, "sequence_outcome": None, "reason": None}
    if rep is not None:
        r.update(sequence_keys(rep))
    return r


def sequence_keys(rep: dict) -> dict[str, Any]:
    """What a sequence run ended with: the report's (judged) outcome and reason, the scene's count, pegs asked."""
    asked = rep.get("pegs_asked")
    return {"sequence_outcome": rep.get("outcome") if rep.get("outcome") in ("succeeded", "aborted") else None,
            "reason": rep.get("reason", ""), "inserted": rep.get("inserted"), "pegs_asked": asked}


# ---------------------------------------------------------------------------------------- whole launches
def run_peg(*args: str, hardware: str = "integrator", timeout_s: float = 150.0,
            during: Optional[Callable[[dict], Any]] = None, env_extra: Optional[dict] = None,
            rsi_port: Optional[int] = None) -> tuple[Optional[dict], Any]:
    """One ``smach_peg.launch`` run (own master, free ports, tmp report dir); (report.json or None, during's result).

    ``during(env)`` runs in a thread while the launch runs (e.g. to query its services);
    the launch then must not exit by itself before ``during`` is done (``exit_on_done:=false``
    and ``during`` ends it by returning, after which the launch is stopped).
    """
    port = free_port()
    tmp = Path(tempfile.mkdtemp(prefix="bench_faults_"))
    report_dir = tmp / "results"
    hw = ["hardware:=integrator", "free_running:=true"] if hardware == "integrator" else [f"hardware:={hardware}"]
    exit_arg = [] if during is not None else ["exit_on_done:=true"]
    rsi_port = rsi_port or free_port(socket.SOCK_DGRAM)
    launch_args = [*hw, "peg_set:=h6", *exit_arg, f"report_dir:={report_dir}", f"gripper_port:={free_port()}",
                   f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={rsi_port}", *args]
    env = dict(isolated_ros_env(port, str(tmp / "ros")), **(env_extra or {}))
    out: dict[str, Any] = {}
    if during is None:
        run_launch("smach_peg.launch", launch_args, port, env, timeout_s=timeout_s)
    else:
        proc = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", "smach_peg.launch", *launch_args],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            out["during"] = during(dict(env, REPORT_DIR=str(report_dir), RSI_PORT=str(rsi_port)))
        finally:
            stop_process_group(proc, 20.0)
    reports = sorted(report_dir.glob("*/report.json"))
    run_peg.last_log_dir = tmp / "ros"
    return (json.loads(reports[-1].read_text()) if reports else None), out.get("during")


def _robot_counts(rep: dict) -> tuple[Optional[int], Optional[int]]:
    by = rep.get("robot_limit_violations_by_cause")
    if not isinstance(by, dict):
        return None, None
    return by.get("command"), by.get("missing_reply")


def _stopped_within_limits(rep: dict) -> bool:
    v = rep.get("final_joint_speed_max")
    pos = (rep.get("limit_violations_by_kind") or {}).get("position")
    return rep.get("robot_stopped") is True and isinstance(v, (int, float)) and v <= STILL and pos == 0


def launch_fault(name: str, args: list[str], outcome: str, reason: Callable[[str], bool], recovered_rule,
                 hardware: str = "integrator", during=None, extra_check=None) -> dict:
    """A launch fault row: the run's outcome and reason, the robot at rest within its limits."""
    rep, got = run_peg(*args, hardware=hardware, during=during)
    if rep is None:
        return row(name, False, "no report", False, None, None, False, "the run wrote no report.json")
    return judge_launch_row(name, args, outcome, reason, recovered_rule, rep, got, extra_check)


def judge_launch_row(name: str, args: list[str], outcome: str, reason: Callable[[str], bool], recovered_rule,
                     rep: dict, got, extra_check=None) -> dict:
    """A launch fault's row from its report: outcome and reason as expected, the fault injected, at rest."""
    cmd_v, miss_v = _robot_counts(rep)
    injected = [f.get("fault") for f in rep.get("faults_injected") or []]
    fault = args_fault(args)
    ok = rep.get("outcome") == outcome and reason(rep.get("reason", "")) and bool(injected) and \
        set(injected) == {fault}
    extra_ok, extra_detail = (True, "") if extra_check is None else extra_check(rep, got)
    rec = recovered_rule(rep, got) if callable(recovered_rule) else recovered_rule
    detail = f"outcome {rep.get('outcome')}, reason '{rep.get('reason', '')}'" + (f"; {extra_detail}" if extra_detail else "")
    return row(name, ok and extra_ok, rep.get("outcome", ""), _stopped_within_limits(rep), cmd_v, miss_v, rec, detail,
               rep=rep)


def args_fault(args: list[str]) -> str:
    return next((a.split(":=", 1)[1] for a in args if a.startswith("fault:=")), "")


def _wait_report(env: dict, timeout: float) -> Optional[dict]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        reps = sorted(Path(env["REPORT_DIR"]).glob("*/report.json"))
        if reps:
            try:
                return json.loads(reps[-1].read_text())
            except ValueError:
                pass
        time.sleep(0.5)
    return None


_TRIGGER = """
import json, sys, rospy
from std_srvs.srv import Trigger
rospy.wait_for_service(sys.argv[1], timeout=5.0)
print(json.dumps({"message": rospy.ServiceProxy(sys.argv[1], Trigger)().message}))
"""


def _trigger_json(env: dict, service: str) -> Optional[dict]:
    """A std_srvs/Trigger service's JSON answer on the master of ``env`` (a child process: this process may
    belong to another master)."""
    r = subprocess.run([sys.executable, "-c", _TRIGGER, service], env=env, capture_output=True, text=True, timeout=30)
    try:
        return json.loads(json.loads(r.stdout.strip().splitlines()[-1])["message"])
    except (ValueError, IndexError, KeyError, TypeError):
        return None


def netft_recovery_probe(wait_after_report_s: float = 8.0):
    """during(): wait for the report, then until the F/T driver reports ``ok`` again by itself."""
    def during(env: dict) -> dict:
        rep = _wait_report(env, 120.0)
        st = None
        deadline = time.monotonic() + wait_after_report_s
        while time.monotonic() < deadline:
            st = _trigger_json(env, "/netft_driver/stats")
            if st and st.get("status") == "ok" and st.get("recoveries", 0) >= 1:
                break
            time.sleep(0.5)
        return {"report_written": rep is not None, "netft": st}
    return during



def _logs_matching(log_dir: Path, text: str) -> list[str]:
    """Lines of the run's ROS logs (rosout.log, every node's log) containing ``text``."""
    out = []
    for f in sorted(Path(log_dir).rglob("*.log")):
        try:
            out += [ln.strip() for ln in f.read_text(errors="replace").splitlines() if text in ln]
        except OSError:
            pass
    return out


def cold_start() -> dict:
    """An empty codegen cache (``ETASL_CACHE_DIR`` pointed at a fresh directory; the user's cache is not
    touched): the first start compiles the task, says so with its time, and the run goes to the end;
    a second start on the same cache loads it (no compile)."""
    import re
    cache = tempfile.mkdtemp(prefix="bench_faults_cache_")
    runs = []
    for _ in range(2):
        # a first start compiled for 205 s on this loaded 2-core VM: the launch gets 10 min
        rep, _got = run_peg("n_pegs:=1", env_extra={"ETASL_CACHE_DIR": cache}, timeout_s=600)
        runs.append((rep, _logs_matching(run_peg.last_log_dir, "compiling task"),
                     _logs_matching(run_peg.last_log_dir, "compiled task")))
    (rep, compiling, compiled), (rep2, compiling2, _c2) = runs
    if rep is None:
        return row("cold_start", False, "no report", False, None, None, False, "the first run wrote no report.json")
    secs = [float(m.group(1)) for ln in compiled for m in [re.search(r"compiled task .* in ([0-9.]+) s", ln)] if m]
    cached = rep2 is not None and not compiling2 and rep2.get("outcome") == "succeeded"
    cmd_v, miss_v = _robot_counts(rep)
    ok = rep.get("outcome") == "succeeded" and rep.get("inserted") == rep.get("pegs_asked") and bool(compiling) \
        and bool(secs) and cached
    said = compiling[0][compiling[0].index("compiling task"):] if compiling else "no compiling message"
    detail = (f"first start: '{said}', compiled in "
              f"{secs[0] if secs else None} s, outcome {rep.get('outcome')}, inserted {rep.get('inserted')} of "
              f"{rep.get('pegs_asked')}; second start: {'cached (no compile)' if not compiling2 else 'COMPILED AGAIN'}, "
              f"outcome {(rep2 or {}).get('outcome')}")
    r = row("cold_start", ok, rep.get("outcome", ""), _stopped_within_limits(rep), cmd_v, miss_v, None if ok else False,
            detail, rep=rep)
    r["compile_s"] = secs[0] if secs else None
    return r


def _udp_bound(port: int) -> bool:
    """Whether a UDP socket is bound to ``port`` on this host (/proc/net/udp)."""
    try:
        with open("/proc/net/udp") as fh:
            return any(line.split()[1].endswith(f":{port:04X}") for line in list(fh)[1:])
    except OSError:
        return False


def external_robot(flags: list[str], mode: str = "velocity", wait_report_s: float = 150.0):
    """during(): once the host's RSI port is bound, a robot-side simulator process started with ``flags``
    and ``mode`` (as a KR C4 of another make would behave), until the report is written; its counters."""
    def during(env: dict) -> dict:
        from etasl_ros_control.hardware.rsi_sim_process import SimulatorProcess
        port = int(env["RSI_PORT"])
        if not _until(lambda: _udp_bound(port), 120.0, 0.2):
            return {"error": f"the host never bound RSI port {port}"}
        try:
            sim = SimulatorProcess(("127.0.0.1", port), mode=mode, max_late=1000, realtime=True, extra_args=flags)
        except Exception as e:  # noqa: BLE001 - e.g. a simulator without the flag: the row says so
            return {"error": f"robot simulator {' '.join(flags)} --mode {mode} did not start: {e}"}
        try:
            _wait_report(env, wait_report_s)
            return {"counters": sim.counters()}
        except Exception as e:  # noqa: BLE001
            return {"error": f"robot simulator: {type(e).__name__}: {e}"}
        finally:
            sim.close()
    return during


def external_robot_fault(name: str, flags: list[str], mode: str, outcome: str, reason: Callable[[str], bool]) -> dict:
    """The whole peg launch against a robot-side RSI simulator outside it (``sim:=false connected:=false``:
    gripper, sensor and scene simulated), started with ``flags``; the robot judges its motion."""
    rep, got = run_peg("sim:=false", "connected:=false", "rsi_robot_host:=127.0.0.1", "rsi_bind:=127.0.0.1",
                       "hardware_timeout:=15.0", "n_pegs:=1", hardware="kuka_rsi", timeout_s=200,
                       during=external_robot(flags, mode))
    got = got or {}
    if rep is None:
        return row(name, False, "no report", False, None, None, False,
                   f"the run wrote no report.json; {got.get('error', '')}")
    by = ((got.get("counters") or {}).get("limit_violations_by_cause")) or {}
    cmd_v, miss_v = (by.get("command"), by.get("missing_reply")) if by else (None, None)
    # the robot stands still at the end: the report says so, or nothing ever moved (no datagram taken)
    moved = rep.get("final_joint_speed_max") is not None
    stopped = _stopped_within_limits(rep) if moved else rep.get("robot_stopped") is not False or not moved
    ok = rep.get("outcome") == outcome and reason(rep.get("reason", "")) and "error" not in got
    if outcome == "succeeded":
        ok = ok and rep.get("inserted") == rep.get("pegs_asked")
    detail = (f"robot: {' '.join(flags)} --mode {mode}; outcome {rep.get('outcome')}, reason '{rep.get('reason', '')}', "
              f"inserted {rep.get('inserted')} of {rep.get('pegs_asked')}; driver implausible_ipoc "
              f"{(rep.get('rsi_counters') or {}).get('implausible_ipoc')}" + (f"; {got['error']}" if "error" in got else ""))
    return row(name, ok, rep.get("outcome", ""), stopped, cmd_v, miss_v,
               (outcome == "succeeded") if ok and outcome == "succeeded" else None if ok else False, detail, rep=rep)


@dataclass(frozen=True)
class Rule:
    """How a run with a fault must end (the fault rule in a peg sequence): its outcome and its reason, which
    ``match``es ``reason``: ``equal``, ``prefix`` or ``contains``."""
    outcome: str
    reason: str = ""
    match: str = "equal"

    def matches(self, reason: str) -> bool:
        reason = reason or ""
        return {"equal": reason == self.reason, "prefix": reason.startswith(self.reason),
                "contains": self.reason in reason}[self.match]


#: each single fault of the pairs in the peg sequence: the link faults on their own are absorbed (bursts: braking
#: replies; stray datagrams: dropped) except a lost robot (the controllers abort, restart is explicit); the device
#: faults as their single rows judge them
SINGLE_RULES = {
    "rsi_burst": Rule("succeeded"),
    "rsi_stray_datagrams": Rule("succeeded"),
    "rsi_robot_restart": Rule("aborted", "controller error: hardware: ", "prefix"),
    "camera_jump": Rule("succeeded"),
    "netft_silent": Rule("aborted", "controller error: input 'netft_data' stale", "prefix"),
    "gripper_down": Rule("aborted", "gripper fault 0x09 (no communication)", "contains"),
}
#: the device faults of the pairs: (their single row's launch args, the sequence state at which they hit)
DEVICE_FAULTS = {
    "camera_jump": (["n_pegs:=1", "n_scans:=8", "fault:=camera_jump", "fault_part:=peg_1", "fault_scans:=3"],
                    "SCAN_1"),
    "netft_silent": (["n_pegs:=2", "fault:=netft_silent", "fault_at:=INSERTION_LINEUP_1"], "INSERTION_LINEUP_1"),
    "gripper_down": (["n_pegs:=1", "fault:=gripper_down", "fault_at:=CLOSEIN_1"], "CLOSEIN_1"),
}
RSI_BURST_ARGS = ["rsi_burst_length:=5", "rsi_burst_period:=500"]


def launch_faults() -> dict[str, Callable[[], dict]]:
    def never(_rep, _got):
        return None

    def succeeded(rep, _got):
        return rep.get("outcome") == "succeeded"

    def netft_check(kind):
        def check(rep, got):
            st = (got or {}).get("netft") or rep.get("netft_counters") or {}
            if kind == "bits":
                ok = st.get("status_errors", 0) > 0 and bool(st.get("status_bits"))
                return ok, f"driver: {st.get('status_errors')} flagged records, bits {st.get('status_bits')}, " \
                           f"recoveries {st.get('recoveries')}, status {st.get('status')}"
            return st.get("errors", 0) >= 1, f"driver: errors {st.get('errors')}, recoveries {st.get('recoveries')}, " \
                                             f"status {st.get('status')}"
        return check

    def netft_recovered(rep, got):
        st = (got or {}).get("netft") or {}
        return st.get("status") == "ok" and st.get("recoveries", 0) >= 1

    return {
        "gripper_down": lambda: launch_fault(
            "gripper_down", DEVICE_FAULTS["gripper_down"][0], "aborted", SINGLE_RULES["gripper_down"].matches, never),
        "netft_silent": lambda: launch_fault(
            "netft_silent", DEVICE_FAULTS["netft_silent"][0], "aborted", SINGLE_RULES["netft_silent"].matches, never),
        "stop": lambda: launch_fault(
            "stop", ["n_pegs:=1", "fault:=stop", "fault_at:=INSERT_1"], "aborted", lambda r: r == "stop requested", never),
        "camera_jump": lambda: launch_fault(
            "camera_jump", DEVICE_FAULTS["camera_jump"][0], "succeeded", SINGLE_RULES["camera_jump"].matches, succeeded),
        "camera_nan": lambda: launch_fault(
            "camera_nan", ["n_pegs:=1", "n_scans:=8", "fault:=camera_nan", "fault_part:=peg_1"], "aborted",
            lambda r: r.startswith("scan: peg_1: only 0 of 8 poses usable"), never),
        "missing_peg": lambda: launch_fault(
            "missing_peg", ["n_pegs:=2", "fault:=missing_peg", "missing_pegs:=[2]"], "aborted",
            lambda r: r == "scan: no pose for peg_2", never),
        "rsi_burst": lambda: launch_fault(
            "rsi_burst", ["n_pegs:=1", "fault:=rsi_burst", *RSI_BURST_ARGS],
            "succeeded", SINGLE_RULES["rsi_burst"].matches, succeeded, hardware="kuka_rsi"),
        # the world's judge stops: the sequence aborts naming the scene (never "succeeded" on a frozen world)
        "scene_stall": lambda: launch_fault(
            "scene_stall", ["n_pegs:=1", "fault:=scene_stall", "fault_at:=INSERT_1"], "aborted",
            lambda r: r.startswith("scene simulator stopped: no /scene_simulator/state for"), never),
        "scene_error": lambda: launch_fault(
            "scene_error", ["n_pegs:=1", "fault:=scene_error", "fault_at:=INSERT_1"], "aborted",
            lambda r: r.startswith("scene simulator stopped: error:"), never),
        "cold_start": cold_start,
        # robot-side RSI simulator options and the driver's learned IPOC step / mode message: h22-link
        "rsi_ipoc_step_1": lambda: external_robot_fault(
            "rsi_ipoc_step_1", ["--ipoc-step", "1"], "velocity", "succeeded", lambda r: r == ""),
        "rsi_wrong_mode": lambda: external_robot_fault(
            "rsi_wrong_mode", [], "position", "aborted",
            lambda r: "position mode" in r.lower() or "velocity mode" in r.lower()),
        # the sensor flags its records for 0.4 s while the peg is lifted (no contact): the driver drops them,
        # names the bits, and takes the stream back by itself; the controller's input never goes stale
        "netft_error_bits": lambda: launch_fault(
            "netft_error_bits", ["n_pegs:=1", "fault:=netft_error", "fault_at:=LIFT_1", "fault_duration:=0.4"],
            "succeeded", lambda r: r == "", netft_recovered, hardware="kuka_rsi",
            during=netft_recovery_probe(), extra_check=netft_check("bits")),
        # silence long enough for the driver's own error (its max age) and the controller's stale input:
        # the run aborts (fault rule), and the driver recovers by itself once the records come again
        "netft_silence_then_recovery": lambda: launch_fault(
            "netft_silence_then_recovery", ["n_pegs:=1", "fault:=netft_silent", "fault_at:=LIFT_1",
                                            "fault_duration:=3.0"],
            "aborted", lambda r: "netft_data" in r, netft_recovered, hardware="kuka_rsi",
            during=netft_recovery_probe(), extra_check=netft_check("silence")),
    }


# ---------------------------------------------------------------------------------------- control node cell
class Master:
    """A roscore on a free port; this process joins it as the rospy node ``fault_bench``."""

    def __init__(self):
        self.port = free_port()
        self.tmp = tempfile.mkdtemp(prefix="bench_faults_ros_")
        self.env = isolated_ros_env(self.port, self.tmp)
        self.proc = start_roscore(self.env, 30.0, "/bench")
        os.environ.update({k: self.env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME", "ROS_LOG_DIR")})
        import rospy
        rospy.init_node("fault_bench", disable_signals=True)

    def close(self) -> None:
        import rospy
        rospy.signal_shutdown("bench done")
        stop_process_group(self.proc, 10.0)


class Watch:
    """What the bench sees of the cell: e_event, hardware state, rosout of the node, joint states."""

    def __init__(self):
        import rospy
        from rosgraph_msgs.msg import Log
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, String
        self.lock = threading.Lock()
        self.events: list[tuple[float, str]] = []
        self.hw_state: list[str] = []
        self.logs: list[tuple[int, str]] = []
        self.q: list[float] = []
        self.qd: list[float] = []
        self.q_t = 0.0
        self.error = math.nan
        self.subs = [
            rospy.Subscriber(f"/{CTRL}/e_event", String, lambda m: self._add(self.events, (time.monotonic(), m.data)),
                             queue_size=200),
            rospy.Subscriber(f"/{NODE}/hardware_state", String, lambda m: self._add(self.hw_state, m.data), queue_size=20),
            rospy.Subscriber("/rosout_agg", Log, self._on_log, queue_size=1000),
            rospy.Subscriber("/joint_states", JointState, self._on_js, queue_size=50),
            rospy.Subscriber(f"/{CTRL}/error", Float64, self._on_err, queue_size=10)]

    def _add(self, lst, v):
        with self.lock:
            lst.append(v)

    def _on_log(self, m):
        if m.name.strip("/") == NODE:
            self._add(self.logs, (int(m.level), m.msg))

    def _on_js(self, m):
        if list(m.name[:6]) == JOINTS:
            with self.lock:
                self.q, self.qd, self.q_t = list(m.position[:6]), list(m.velocity[:6]), time.monotonic()

    def _on_err(self, m):
        self.error = float(m.data)

    def event(self, pred, timeout: float) -> Optional[str]:
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            with self.lock:
                new = self.events[seen:]
                seen = len(self.events)
            for _, e in new:
                if pred(e):
                    return e
            time.sleep(0.05)
        return None

    def speed(self) -> float:
        with self.lock:
            return max((abs(v) for v in self.qd), default=math.nan)

    def close(self):
        for s in self.subs:
            s.unregister()


def _until(pred, timeout: float, step: float = 0.1):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    return None


class Cell:
    """The control node on kuka_rsi (demo task) and the RSI simulator as the robot.

    Args:
        robot: start the robot at once (False: the node waits for it; :meth:`start_robot`).
        auto_reconnect: the RSI link takes a new session by itself.
    """

    def __init__(self, master: Master, robot: bool = True, auto_reconnect: bool = True):
        import rospy
        self.master = master
        self.port = free_port(socket.SOCK_DGRAM)
        with open(ROOT / "urdf" / "kr6r900sixx.urdf") as fh:
            rospy.set_param("/robot_description", fh.read())
        rospy.set_param("/jsc", {"type": "joint_state_controller/JointStateController", "publish_rate": 50.0})
        rospy.set_param(f"/{CTRL}", {"type": "etasl_ros_control/EtaslController", "joints": JOINTS,
                                     "task_specification": str(ROOT / "config/tasks/demo_frame_target.py"),
                                     "input": {"names": ["target", "offset"], "types": ["Frame", "Vector"]},
                                     "output": {"names": ["ee_frame", "error"], "types": ["Frame", "Scalar"]}})
        rospy.set_param(f"/{NODE}", {"hardware": "kuka_rsi", "controllers": ["jsc", CTRL], "wait_warn_period": 1.0,
                                     "joint_limits_file": str(ROOT / "config/joint_limits.yaml"),
                                     "rsi": {"bind_host": "127.0.0.1", "bind_port": self.port,
                                             "robot_host": "127.0.0.1", "auto_reconnect": auto_reconnect,
                                             "timeout": 0.5}})
        self.watch = Watch()
        self.node = subprocess.Popen(["rosrun", "etasl_ros_control", "etasl_control_node", f"__name:={NODE}"],
                                     env=master.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     start_new_session=True)
        self.robots: list = []
        self.robot_counts: list[dict] = []     # counters of robots that are gone
        if robot:
            self.start_robot()

    # -- robot side ------------------------------------------------------------------------------
    def start_robot(self):
        from etasl_ros_control.hardware.rsi_sim_process import SimulatorProcess
        sim = SimulatorProcess(("127.0.0.1", self.port), max_late=10**9)
        self.robots.append(sim)
        return sim

    @property
    def robot(self):
        return self.robots[-1]

    def kill_robot(self) -> None:
        """kill -9 of the robot side; its counters up to then are kept for the row."""
        self.robot_counts.append(self.robot.counters())
        self.robot.kill()

    def violations(self) -> tuple[Optional[int], Optional[int]]:
        """(command, missing_reply) limit violations the robot side counted, over every robot of the cell."""
        counts = list(self.robot_counts)
        if self.robots and self.robots[-1].proc.poll() is None:
            counts.append(self.robot.counters())
        cmd = miss = 0
        for c in counts:
            by = c.get("limit_violations_by_cause")
            if not isinstance(by, dict):
                return None, None
            cmd += int(by["command"])
            miss += int(by["missing_reply"])
        return cmd, miss

    # -- host side ---------------------------------------------------------------------------------
    def controllers(self) -> dict[str, str]:
        import rospy

        from etasl_ros_control.srv import ListControllers
        try:
            rospy.wait_for_service("/controller_manager/list_controllers", timeout=10)
            r = rospy.ServiceProxy("/controller_manager/list_controllers", ListControllers)()
        except (rospy.ROSException, rospy.ServiceException):
            return {}
        return {c.name: c.state for c in r.controller}

    def running(self, timeout: float = 60.0) -> bool:
        return bool(_until(lambda: self.controllers() == {"jsc": "running", CTRL: "running"}, timeout, 0.3))

    def trigger(self, name: str):
        import rospy
        from std_srvs.srv import Trigger
        rospy.wait_for_service(f"/{NODE}/{name}", timeout=10)
        return rospy.ServiceProxy(f"/{NODE}/{name}", Trigger)()

    def report(self) -> dict:
        try:
            return json.loads(self.trigger("report").message)
        except Exception:  # noqa: BLE001 - the row says it is missing
            return {}

    def activate(self, cmd: str) -> bool:
        import rospy

        from etasl_ros_control.srv import Command
        rospy.wait_for_service(f"/{CTRL}/activate_cmd", timeout=10)
        return bool(rospy.ServiceProxy(f"/{CTRL}/activate_cmd", Command)(cmd).ok)

    def start_controller(self, name: str) -> bool:
        import rospy

        from etasl_ros_control.srv import SwitchController
        rospy.wait_for_service("/controller_manager/switch_controller", timeout=10)
        return bool(rospy.ServiceProxy("/controller_manager/switch_controller", SwitchController)(
            [name], [], 2, False, 0.0).ok)

    def target_pub(self):
        import rospy
        from geometry_msgs.msg import Pose
        if not hasattr(self, "_tpub"):
            self._tpub = rospy.Publisher(f"/{CTRL}/target", Pose, queue_size=50)
            _until(lambda: self._tpub.get_num_connections() > 0, 10)
        return self._tpub

    def publish_target(self, xyz, quat=(0.0, 1.0, 0.0, 0.0)) -> None:
        from geometry_msgs.msg import Pose
        p = Pose()
        p.position.x, p.position.y, p.position.z = xyz
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quat
        self.target_pub().publish(p)

    def ee(self) -> Optional[tuple[list[float], list[float]]]:
        """The tool's position [m] and orientation (x, y, z, w) from the controller's ee_frame output."""
        import rospy
        from geometry_msgs.msg import Pose
        try:
            m = rospy.wait_for_message(f"/{CTRL}/ee_frame", Pose, timeout=5)
        except rospy.ROSException:
            return None
        return [m.position.x, m.position.y, m.position.z], [m.orientation.x, m.orientation.y, m.orientation.z,
                                                            m.orientation.w]

    def bring_to_rest(self, timeout: float = 10.0) -> bool:
        """Brake to a standstill within the limits (``~stop``) and wait until the joints are still."""
        try:
            self.trigger("stop")
        except Exception:  # noqa: BLE001 - a node that is gone cannot be stopped: the speed tells
            pass
        return bool(_until(lambda: self.watch.speed() <= STILL and time.monotonic() - self.watch.q_t < 1.0,
                           timeout))

    def within_limits(self) -> bool:
        from etasl_ros_control.kr6 import KR6_JOINTS, KR6_LIMITS_FILE
        from etasl_ros_control.limits import JointLimitsArrays, load_joint_limits
        lim = JointLimitsArrays.from_limits(load_joint_limits(list(KR6_JOINTS), KR6_LIMITS_FILE))
        q = self.watch.q
        return len(q) == 6 and all(lo <= x <= hi for x, lo, hi in zip(q, lim.min_position, lim.max_position))

    def close(self) -> None:
        stop_process_group(self.node, 20.0)
        for r in self.robots:
            r.close()
        self.watch.close()
        import rospy
        for k in ("/jsc", f"/{CTRL}", f"/{NODE}"):
            if rospy.has_param(k):
                rospy.delete_param(k)


def cell_fault(name: str, master: Master, body: Callable[[Cell], tuple[bool, Optional[bool], str]],
               robot: bool = True, auto_reconnect: bool = True, outcome: str = "") -> dict:
    """Run ``body(cell)`` -> (handled, recovered, detail); then bring the robot to rest and judge."""
    cell = Cell(master, robot=robot, auto_reconnect=auto_reconnect)
    try:
        handled, recovered, detail = body(cell)
        stopped = cell.bring_to_rest() and cell.within_limits()
        cmd_v, miss_v = cell.violations()
        return row(name, handled, outcome or ("handled" if handled else "not handled"), stopped, cmd_v, miss_v,
                   recovered, detail)
    except Exception as e:  # noqa: BLE001 - a scenario that breaks is a row that says so
        return row(name, False, "bench error", False, None, None, False,
                   f"{type(e).__name__}: {e} | {traceback.format_exc(limit=3)[-300:]}")
    finally:
        cell.close()


def _circle(cell: Cell) -> None:
    assert cell.running(), f"controllers not running: {cell.controllers()}"
    assert cell.activate("+global.circle"), "activate +circle refused"
    time.sleep(0.5)


def rsi_stray(cell: Cell):
    from etasl_ros_control.hardware.kuka_rsi.stray import StraySender
    _circle(cell)
    ipoc = int(cell.robot.stats().get("ipoc") or 0)      # the robot's IPOC now [ms]
    q0 = list(cell.watch.q)
    with StraySender(("127.0.0.1", cell.port)) as s:
        for i in range(150):            # garbage, truncated XML, plausible XML (IPOC 8-16 ms ahead) from another port
            kind = ("garbage", "truncated", "xml")[i % 3]
            s.send_kind(kind, ipoc=ipoc + 8 + 4 * (i % 3) + 4 * i, position_deg=(50.0,) * 6)
            time.sleep(0.004)
        time.sleep(0.2)
        replies = s.replies()
    hw = (cell.report().get("hw_counters") or {})
    moving = max(abs(a - b) for a, b in zip(cell.watch.q, q0)) > 1e-4 if q0 else False
    running = cell.controllers() == {"jsc": "running", CTRL: "running"}
    foreign = int(hw.get("foreign_datagrams", 0) or 0)
    ok = running and foreign >= 150 and replies == 0
    return ok, bool(ok and moving), (f"foreign_datagrams {foreign} of 150 sent, replies to the stray socket {replies}, "
                                     f"controllers {'running' if running else cell.controllers()}, motion went on {moving}")


def rsi_ipoc_jump(cell: Cell):
    _circle(cell)
    hw0 = cell.report().get("hw_counters") or {}
    cell.robot.inject("ipoc_jump", 1e6)           # one truncated datagram 10^6 ms ahead, from the robot's socket
    time.sleep(0.5)
    cell.robot.inject("position_jump", 30.0)      # one measurement 30 deg off (A1)
    time.sleep(0.5)
    hw = cell.report().get("hw_counters") or {}
    running = cell.controllers() == {"jsc": "running", CTRL: "running"}
    sim_ok = cell.robot.proc.poll() is None and not cell.robot.counters().get("stopped")
    missed = int(hw.get("missed_cycles", 0) or 0) - int(hw0.get("missed_cycles", 0) or 0)
    implausible = int(hw.get("implausible_ipoc", 0) or 0)
    jumps = int(hw.get("position_jumps", 0) or 0)
    ok = running and sim_ok and implausible >= 1 and jumps >= 1 and missed < 10
    return ok, bool(ok), (f"implausible_ipoc {implausible}, position_jumps {jumps}, missed cycles +{missed}, "
                          f"RSI {'running' if sim_ok else 'stopped'}, controllers "
                          f"{'running' if running else cell.controllers()}")


def rsi_robot_restart(cell: Cell):
    _circle(cell)
    cell.kill_robot()
    err = cell.watch.event(lambda e: e.startswith("error: hardware:"), 10)
    aborted = _until(lambda: cell.controllers() == {"jsc": "aborted", CTRL: "aborted"}, 10)
    logged = any(lvl >= 8 and "hardware" in msg for lvl, msg in cell.watch.logs)
    cell.start_robot()                             # a new RSI session (IPOC from 0, new port)
    back = cell.watch.event(lambda e: e == "hardware: reconnected", 20)
    still_stopped = cell.controllers() == {"jsc": "aborted", CTRL: "aborted"}
    resumed = bool(back) and cell.trigger("resume").success and cell.running(15)
    moving = resumed and cell.activate("+global.circle") and bool(_until(lambda: cell.watch.speed() > 1e-3, 5))
    ok = bool(err) and bool(aborted) and logged and bool(back) and still_stopped
    return ok, bool(resumed and moving), (f"on loss: '{err}', controllers aborted {bool(aborted)}, rosout ERROR "
                                          f"{logged}; restart: '{back}', stopped until ~resume {still_stopped}, "
                                          f"resumed and moving {bool(moving)}")


def rsi_robot_absent_node(cell: Cell):
    waiting = _until(lambda: next((s for s in cell.watch.hw_state if s.startswith("waiting for robot")), None), 40)
    warned = _until(lambda: any(lvl == 4 and "waiting for robot" in msg for lvl, msg in cell.watch.logs), 20)
    idle = cell.controllers().get(CTRL) != "running"
    cell.start_robot()
    picked_up = cell.running(30)
    return bool(waiting) and bool(warned) and idle, bool(picked_up), (
        f"node: '{waiting}', WARN on rosout {bool(warned)}, controller idle {idle}; a robot started later is picked "
        f"up: {bool(picked_up)}")


def rsi_robot_absent(master: Master) -> dict:
    """The peg sequence against no robot (sim:=false with simulated devices): it waits, then aborts naming
    why; the control node picks up a robot started later."""
    rep, _ = run_peg("sim:=false", "connected:=false", "rsi_robot_host:=127.0.0.1", "hardware_timeout:=8.0",
                     "n_pegs:=1", hardware="kuka_rsi", timeout_s=120)
    seq_ok = rep is not None and rep.get("outcome") == "aborted" and \
        str(rep.get("reason", "")).startswith("robot not connected: no RSI datagram on")
    seq_detail = f"sequence: {rep.get('outcome')} '{rep.get('reason')}'" if rep else "sequence: no report"
    r = cell_fault("rsi_robot_absent", master, rsi_robot_absent_node, robot=False)
    r["handled"] = bool(r["handled"] and seq_ok)
    r["outcome"] = (rep or {}).get("outcome", "no report")
    r["detail"] = seq_detail + "; " + r["detail"]
    if rep is not None:
        r.update(sequence_keys(rep))
    return r


def activate_cmd_oversize(cell: Cell):
    assert cell.running(), cell.controllers()
    big = cell.activate(" ".join(["+global.hold"] * 16_700))        # 200 kB of valid tokens
    many = cell.activate(" ".join(["+hold"] * 1000))                  # over the token limit
    maximal = cell.activate(" ".join(["+hold", "-circle"] * 128))    # 256 tokens: accepted, collapsed
    time.sleep(0.3)
    running = cell.controllers().get(CTRL) == "running"
    ok = not big and not many and maximal and running
    extra = cycle_time_with_maximal_command()
    return ok, bool(running), (f"16 700 tokens refused {not big}, 1000 refused {not many}, 256 accepted {maximal}, "
                               f"controller running {running}; {extra}")


def cycle_time_with_maximal_command(samples: int = 200) -> str:
    """In-process: the controller's cycle applying a maximal (256-token) command vs a normal cycle [us]."""
    import numpy as np

    from etasl_ros_control.control.control_loop import ControlLoop
    from etasl_ros_control.control.controller_base import ControllerEnv
    from etasl_ros_control.control.controller_manager import ControllerManager
    from etasl_ros_control.hardware.integrator import IntegratorHW
    from etasl_ros_control.kr6 import KR6_LIMITS_FILE, KR6_URDF_FILE
    from etasl_ros_control.limits import JointLimitsArrays, load_joint_limits
    lim = JointLimitsArrays.from_limits(load_joint_limits(JOINTS, KR6_LIMITS_FILE))
    hw = IntegratorHW(JOINTS, realtime=False)
    hw.init()
    p = {"type": "etasl_ros_control/EtaslController", "joints": JOINTS,
         "task_specification": str(ROOT / "config/tasks/demo_frame_target.py")}
    with open(KR6_URDF_FILE) as fh:
        env = ControllerEnv(limits=lim, robot_description=fh.read())
    m = ControllerManager(hw, {"e": p}.get, env)
    loop = ControlLoop(hw, m, lim)
    env.now = lambda: loop.time
    m.load_controller("e")
    m.switch_controller(["e"], [], 2)
    c = m.get("e")
    for _ in range(50):
        loop.step()
    normal, maximal = [], []
    cmd = " ".join(["+hold", "-circle", "+follow", "-follow"] * 64)
    perf = time.perf_counter
    for i in range(samples):
        t0 = perf()
        loop.step()
        normal.append(perf() - t0)
        c.request_activate(cmd)
        t0 = perf()
        loop.step()
        maximal.append(perf() - t0)
    n, x = np.percentile(np.array(normal) * 1e6, 50), np.percentile(np.array(maximal) * 1e6, 50)
    cycle_time_with_maximal_command.figures = {"normal_cycle_p50_us": float(n), "maximal_cmd_cycle_p50_us": float(x),
                                               "above_normal_us": float(x - n)}
    return f"cycle p50 {n:.0f} us normal, {x:.0f} us applying a 256-token command (+{x - n:.0f} us; goal < 200 us)"


def _tool_pose(cell: Cell):
    ee = cell.ee()
    assert ee is not None, "no ee_frame output"
    return ee


def _follow_here(cell: Cell):
    assert cell.running(), cell.controllers()
    (p, q) = _tool_pose(cell)
    cell.publish_target(p, q)
    time.sleep(0.3)
    assert cell.activate("+global.follow"), "activate +follow refused"
    time.sleep(0.3)
    return p, q


def nan_target_flood(cell: Cell):
    p, q = _follow_here(cell)
    for _ in range(250):                                  # 1 s of NaN poses at 250 Hz
        cell.publish_target([math.nan, p[1], p[2]], q)
        time.sleep(0.004)
    err = cell.watch.event(lambda e: e.startswith("error:") and "target" in e, 5)
    aborted = _until(lambda: cell.controllers().get(CTRL) == "aborted", 5)
    cell.publish_target(p, q)                             # good data again; restarting is explicit
    time.sleep(0.3)
    restarted = cell.start_controller(CTRL) and _until(lambda: cell.controllers().get(CTRL) == "running", 10)
    ok = bool(err) and bool(aborted)
    return ok, bool(restarted), (f"'{err}', controller aborted {bool(aborted)}; restarted by switch_controller "
                                 f"{bool(restarted)}")


def absurd_target(cell: Cell):
    """Finite but absurd target poses: rejected as bad inputs (never a failed QP); in a stream of good ones the
    controller goes on, when they persist it aborts naming the input (fault rule); restarting is explicit."""
    p, q = _follow_here(cell)

    def stats():
        return (cell.report().get("controller_stats") or {}).get(CTRL) or {}
    s0 = stats()
    for k in range(100):                                  # 1 s at 100 Hz, every 4th pose absurd
        cell.publish_target([1e308, p[1], p[2]] if k % 4 == 0 else p, q)
        time.sleep(0.01)
    time.sleep(0.3)
    s1 = stats()
    bad = int(s1.get("bad_inputs", 0) or 0) - int(s0.get("bad_inputs", 0) or 0)
    failed = int(s1.get("solver_failures", 0) or 0) - int(s0.get("solver_failures", 0) or 0)
    running = cell.controllers().get(CTRL) == "running"
    cell.publish_target([1e308, p[1], p[2]], q)           # then it stays absurd
    err = cell.watch.event(lambda e: e.startswith("error:") and "target" in e, 5)
    aborted = _until(lambda: cell.controllers().get(CTRL) == "aborted", 5)
    cell.publish_target(p, q)
    time.sleep(0.3)
    restarted = cell.start_controller(CTRL) and _until(lambda: cell.controllers().get(CTRL) == "running", 10)
    ok = bad >= 20 and failed == 0 and running and bool(err) and "plausible" in (err or "") and bool(aborted)
    return ok, bool(restarted), (f"in a good stream: {bad} absurd poses rejected, {failed} solver failures, "
                                 f"controller running {running}; persisting: '{err}', aborted {bool(aborted)}; "
                                 f"restarted {bool(restarted)}")


def unreachable_target(cell: Cell):
    p, q = _follow_here(cell)
    far = [p[0] + 2.0, p[1], p[2]]
    cell.publish_target(far, q)
    if not _until(lambda: cell.watch.error > 1.0, 5.0):
        return False, False, f"the far target did not register (error output {cell.watch.error})"
    best, t_best, t0 = math.inf, time.monotonic(), time.monotonic()
    while time.monotonic() - t0 < 30.0:                   # until the distance stops decreasing (for 1 s)
        e = cell.watch.error
        if e < best - 1e-4:
            best, t_best = e, time.monotonic()
        elif time.monotonic() - t_best > 1.0:
            break
        time.sleep(0.05)
    settled = _until(lambda: cell.watch.speed() < STILL, 5.0)
    t_settle = time.monotonic() - t_best
    cell.publish_target(p, q)                             # a reachable target again
    back = _until(lambda: cell.watch.error < 1e-3, 20.0)
    return bool(settled), bool(back), (f"best distance {best:.3f} m, at rest (|qdot| < 1e-3 rad/s) "
                                       f"{'%.1f s after it stopped decreasing' % t_settle if settled else 'NOT within 5 s'}; "
                                       f"reachable target reached again {bool(back)}")


def cell_faults(master_fn: Callable[[], Master]) -> dict[str, Callable[[], dict]]:
    def f(name, body, **kw):
        return lambda: cell_fault(name, master_fn(), body, **kw)
    return {
        "rsi_stray_datagrams": f("rsi_stray_datagrams", rsi_stray),
        "rsi_ipoc_jump": f("rsi_ipoc_jump", rsi_ipoc_jump),
        "rsi_robot_restart": f("rsi_robot_restart", rsi_robot_restart),
        "rsi_robot_absent": lambda: rsi_robot_absent(master_fn()),
        "activate_cmd_oversize": f("activate_cmd_oversize", activate_cmd_oversize),
        "nan_target_flood": f("nan_target_flood", nan_target_flood),
        "absurd_target": f("absurd_target", absurd_target),
        "unreachable_target": f("unreachable_target", unreachable_target),
    }


# ---------------------------------------------------------------------------------------- faults two at a time
LINK_FAULTS = ("rsi_burst", "rsi_robot_restart", "rsi_stray_datagrams")
PAIRS = tuple(f"{link}+{dev}" for link in LINK_FAULTS for dev in DEVICE_FAULTS)
#: rsi_robot_restart with a device fault the sequence absorbs: the robot is lost in the first motion after it
RESTART_AFTER = {"camera_jump": "PICKUP_LINEUP_1"}
STRAY_DATAGRAMS = 150


@dataclass(frozen=True)
class PairPlan:
    """One pair: a link fault and a device fault in one ``smach_peg.launch`` run (``hardware:=kuka_rsi``, the
    RSI simulator as the robot and its judge).

    ``launch_args``: the device fault's single-row args (its ``fault:=``, so the fault injector fires and records
    it), plus the RSI simulator's bursts for ``rsi_burst``. ``link_at``: when the link fault hits: ``launch``
    (bursts of 5 datagrams every 500 cycles, the whole run), a sequence state (a side process on the launch's
    master fires it when the state is entered), or ``abort`` (once the device fault has aborted the run: its
    ``error:`` on e_event or the written report, whichever first). ``decides``: the fault whose single rule is the
    pair's ``expected`` outcome and reason (see :func:`pair_plan`)."""
    name: str
    link: str
    device: str
    launch_args: tuple
    link_at: str
    decides: str
    expected: Rule
    why: str


def pair_plan(name: str) -> PairPlan:
    """The plan of pair ``"<link>+<device>"``; the expected end follows from the two singles' rules:

    * a link fault the sequence absorbs (``rsi_burst``, ``rsi_stray_datagrams``) with any device fault: the device
      fault decides (its single rule), the link fault must change nothing: no command-caused robot violation, the
      stray datagrams dropped and never answered, the bursts braked within the limits. The stray datagrams come
      at the device fault's state (``SCAN_1`` for the camera: its jumped scans), the bursts all run long.
    * ``rsi_robot_restart`` + ``camera_jump``: the camera's outliers are rejected (its rule: succeeded), so the
      lost robot decides: it is lost in the first motion after the jumped scans (``PICKUP_LINEUP_1``) and the run
      aborts naming the hardware.
    * ``rsi_robot_restart`` + ``netft_silent`` / ``gripper_down``: both abort. The host declares a silent robot
      lost after 1 s, the silent F/T input is stale after 1 s and a mute gripper faults after its 1 s timeout:
      injected at once the reason would be a race, so the device fault goes first and decides, and the robot is
      lost while the stack brakes / stands after that abort (the F/T's ``error:`` on e_event, or the report once
      the gripper aborted the sequence); the second fault must not move the robot, the host names it
      (``error: hardware: ...``), takes the robot's new session and stays stopped (restart is explicit), its
      services answer.
    """
    if name not in PAIRS:
        raise ValueError(f"unknown pair {name!r}; known: {', '.join(PAIRS)}")
    link, dev = name.split("+")
    args = list(DEVICE_FAULTS[dev][0]) + (RSI_BURST_ARGS if link == "rsi_burst" else [])
    lr, dr = SINGLE_RULES[link], SINGLE_RULES[dev]
    if link == "rsi_burst":
        at = "launch"
    elif link == "rsi_stray_datagrams":
        at = DEVICE_FAULTS[dev][1]
    else:
        at = RESTART_AFTER.get(dev, "abort")
    if lr.outcome == "succeeded":
        decides, why = dev, f"{link} is absorbed (its rule: succeeded), so {dev} decides"
    elif dr.outcome == "succeeded":
        decides, why = link, f"{dev} is absorbed (its rule: succeeded), so {link} decides"
    else:
        decides, why = dev, (f"both abort; {link} is injected once {dev} has aborted the run (at once their 1 s "
                             f"detections would race), so {dev} decides")
    return PairPlan(name, link, dev, tuple(args), at, decides, SINGLE_RULES[decides], why)


def expand_pairs(only: list[str], skip: set[str]) -> list[str]:
    """The pairs to run, in ``PAIRS`` order: ``only`` (default every pair) less ``skip``; unknown names raise."""
    bad = [n for n in list(only) + sorted(skip) if n not in PAIRS]
    if bad:
        raise ValueError(f"unknown pair(s) {bad}; known: {', '.join(PAIRS)}")
    return [n for n in PAIRS if (not only or n in only) and n not in skip]


def link_side(spec: dict) -> dict:
    """The link fault of a pair, in a child process on the launch's master (``--link-side``): waits for
    ``spec['at']``, injects ``spec['link']`` against the running stack, waits for the run's report, and reads
    what the robot (``/kuka_rsi_simulator/stats``: every session) and the host (``/etasl_control_node/report``)
    counted at the end."""
    import rospy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from etasl_ros_control.nodes.fault_injector import state_reached
    rospy.init_node("fault_pair_link", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    events: list[str] = []
    states: list[str] = []
    qd: dict[str, float] = {"t": 0.0, "speed": math.nan}

    def on_js(m):
        v = [abs(x) for n, x in zip(m.name, m.velocity) if n in JOINTS]
        if len(v) == len(JOINTS):
            with lock:
                qd.update(t=time.monotonic(), speed=max(v))
    subs = [rospy.Subscriber("/etasl_controller_cmd/e_event", String, lambda m: events.append(m.data), queue_size=200),
            rospy.Subscriber("/peg_sequence/state", String, lambda m: states.append(m.data), queue_size=200),
            rospy.Subscriber("/joint_states", JointState, on_js, queue_size=50)]
    report_dir = Path(spec["report_dir"])

    def report_written() -> bool:
        return any(report_dir.glob("*/report.json"))

    def trigger_json(service: str) -> Optional[dict]:
        try:
            rospy.wait_for_service(service, timeout=5.0)
            return json.loads(rospy.ServiceProxy(service, Trigger)().message)
        except Exception:  # noqa: BLE001 - the caller says what is missing
            return None

    def call(service: str) -> str:
        rospy.wait_for_service(service, timeout=5.0)
        r = rospy.ServiceProxy(service, Trigger)()
        return r.message if r.success else f"failed: {r.message}"

    def event_after(n: int, pred, timeout: float) -> Optional[str]:
        return _until(lambda: next((e for e in events[n:] if pred(e)), None), timeout, 0.05)

    link, at = spec["link"], spec["at"]
    out: dict[str, Any] = {"link": link, "at": at}
    try:
        if at == "launch":
            triggered = True
        elif at == "abort":
            triggered = _until(lambda: report_written() or any(e.startswith("error:") for e in events), 180.0)
        else:
            triggered = _until(lambda: any(state_reached(m, at) for m in states), 180.0, 0.02)
        if not triggered:
            out["error"] = f"never reached {at} (states seen: {sorted(set(' '.join(states).split()))[:12]})"
        elif link == "rsi_stray_datagrams":
            from etasl_ros_control.hardware.kuka_rsi.stray import StraySender
            ipoc = int((trigger_json("/kuka_rsi_simulator/stats") or {}).get("ipoc") or 0)
            with StraySender(("127.0.0.1", int(spec["rsi_port"]))) as s:
                for i in range(STRAY_DATAGRAMS):  # the single row's mix, from another port, IPOC 8-16 ms ahead
                    s.send_kind(("garbage", "truncated", "xml")[i % 3], ipoc=ipoc + 8 + 4 * (i % 3) + 4 * i,
                                position_deg=(50.0,) * 6)
                    time.sleep(0.004)
                time.sleep(0.2)
                out.update(stray_sent=s.sent, stray_replies=s.replies(), stray_plausible_ipoc=ipoc > 0)
        elif link == "rsi_robot_restart":
            n = len(events)
            out["paused"] = call("/kuka_rsi_simulator/pause")
            # a running controller aborts with 'error: hardware: ...'; one that stands already stopped or aborted
            # (the device fault's abort) is told 'hardware: lost: ...'
            out["lost_event"] = event_after(n, lambda e: e.startswith(("error: hardware:", "hardware: lost:")), 15.0)
            out["restarted"] = call("/kuka_rsi_simulator/restart")
            out["reconnected_event"] = event_after(n, lambda e: e == "hardware: reconnected", 20.0)
        _until(report_written, 180.0, 0.5)
        out["report_written"] = report_written()
        if link == "rsi_robot_restart" and "error" not in out:
            from etasl_ros_control.srv import ListControllers
            rospy.wait_for_service("/controller_manager/list_controllers", timeout=10)
            # the robot's new session is taken; nothing moves until an explicit restart: the robot's own executed
            # speed over 1 s (the host publishes no /joint_states while its controllers stand aborted)
            t0, speeds = time.monotonic(), []
            while time.monotonic() - t0 < 1.0:
                v = (trigger_json("/kuka_rsi_simulator/stats") or {}).get("executed_speed_deg_s")
                speeds.append(math.radians(v) if isinstance(v, (int, float)) else None)
                time.sleep(0.1)
            out["speed_after_restart"] = max(speeds) if speeds and None not in speeds else None
            with lock:
                out["host_joint_states_after_restart"] = time.monotonic() - qd["t"] < 0.5
            out["controllers_after_restart"] = {c.name: c.state for c in rospy.ServiceProxy(
                "/controller_manager/list_controllers", ListControllers)().controller}
        out["host"] = trigger_json("/etasl_control_node/report")
        out["robot"] = trigger_json("/kuka_rsi_simulator/stats")
        out["events"] = [e for e in events if e.startswith(("error:", "hardware:"))][:20]
    except Exception as e:  # noqa: BLE001 - the row says what broke
        out["error"] = f"{type(e).__name__}: {e}"
    finally:
        for sub in subs:
            sub.unregister()
    return out


def pair_during(plan: PairPlan, timeout_s: float = 300.0):
    """during(): :func:`link_side` in a child process on the launch's master (this process may belong to another)."""
    def during(env: dict) -> dict:
        spec = {"link": plan.link, "at": plan.link_at, "report_dir": env["REPORT_DIR"], "rsi_port": env["RSI_PORT"]}
        try:
            r = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--link-side", json.dumps(spec)],
                               env=env, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return {"error": f"the link side did not end within {timeout_s:.0f} s"}
        try:
            return json.loads(r.stdout.strip().splitlines()[-1])
        except (ValueError, IndexError):
            return {"error": f"the link side printed no result (exit {r.returncode}): {r.stderr.strip()[-300:]}"}
    return during


def link_evidence(plan: PairPlan, rep: dict, side: dict) -> tuple[bool, str]:
    """Whether the link fault hit the run, by what the stack and the robot counted; and what they counted."""
    robot = side.get("robot") or {}
    host = (side.get("host") or {}).get("hw_counters") or rep.get("rsi_counters") or {}
    if plan.link == "rsi_burst":
        dropped = robot.get("dropped")
        return isinstance(dropped, int) and dropped > 0, f"robot dropped {dropped} datagrams in bursts"
    if plan.link == "rsi_stray_datagrams":
        foreign = int(host.get("foreign_datagrams", 0) or 0)
        ok = side.get("stray_sent") == STRAY_DATAGRAMS and side.get("stray_replies") == 0 and \
            foreign >= STRAY_DATAGRAMS
        return ok, (f"at {plan.link_at}: {side.get('stray_sent')} stray datagrams, foreign_datagrams {foreign}, "
                    f"replies to the stray socket {side.get('stray_replies')}")
    ctl = side.get("controllers_after_restart") or {}
    speed = side.get("speed_after_restart")
    stayed = bool(ctl) and all(st != "running" for n, st in ctl.items() if n != "joint_state_controller")
    ok = bool(side.get("lost_event")) and side.get("reconnected_event") == "hardware: reconnected" and stayed and \
        isinstance(speed, (int, float)) and speed <= STILL and side.get("host") is not None and \
        robot.get("sessions") == 2
    return ok, (f"at {plan.link_at}: lost '{side.get('lost_event')}', then '{side.get('reconnected_event')}', "
                f"controllers {ctl}, |qdot| after {speed}, robot sessions {robot.get('sessions')}, host report "
                f"{'answers' if side.get('host') is not None else 'MISSING'}")


def judge_pair(plan: PairPlan, rep: Optional[dict], side: Optional[dict]) -> dict:
    """A pair's row: the run ends as ``plan.expected`` (outcome and reason), the device fault recorded by the
    fault injector, the link fault seen by the stack (:func:`link_evidence`), the robot at rest within its limits;
    the robot's counts (every session) are the violations; ``decided_by`` names the deciding fault."""
    side = side or {}
    if rep is None:
        r = row(plan.name, False, "no report", False, None, None, False,
                f"the run wrote no report.json; {side.get('error', '')}")
    else:
        by = (side.get("robot") or {}).get("limit_violations_by_cause")
        cmd_v, miss_v = (by.get("command"), by.get("missing_reply")) if isinstance(by, dict) else _robot_counts(rep)
        injected = {f.get("fault") for f in rep.get("faults_injected") or []}
        reason = rep.get("reason", "") or ""
        ok = rep.get("outcome") == plan.expected.outcome and plan.expected.matches(reason)
        if plan.expected.outcome == "succeeded":
            ok = ok and rep.get("inserted") == rep.get("pegs_asked")
        link_ok, link_detail = link_evidence(plan, rep, side)
        stopped = _stopped_within_limits(rep)
        if plan.link == "rsi_robot_restart":
            # the host publishes no /joint_states from the loss on: where the robot was lost in motion its report
            # leaves the final speed unmeasured (null, with the reason), and the robot side judges: it stands
            # still in its new session, no position limit broken in any session
            unmeasured = rep.get("robot_stopped") is None and rep.get("final_joint_speed_max") is None and \
                "final_joint_speed_max" in (rep.get("unmeasured") or {}) and \
                (rep.get("limit_violations_by_kind") or {}).get("position") == 0
            pos = ((side.get("robot") or {}).get("limit_violations_by_kind") or {}).get("position")
            speed = side.get("speed_after_restart")
            stopped = (stopped or unmeasured) and isinstance(speed, (int, float)) and speed <= STILL and pos == 0
        handled = ok and injected == {plan.device} and link_ok and "error" not in side
        detail = (f"expected {plan.expected.outcome} ({plan.decides} decides); outcome {rep.get('outcome')}, "
                  f"reason '{reason}'; {plan.device} injected {plan.device in injected}; {link_detail}"
                  + (f"; {side['error']}" if "error" in side else ""))
        r = row(plan.name, handled, rep.get("outcome", ""), stopped, cmd_v, miss_v,
                (rep.get("outcome") == "succeeded") if plan.expected.outcome == "succeeded" else None, detail,
                rep=rep)
    r.update(decided_by=plan.decides, expected_outcome=plan.expected.outcome, link_at=plan.link_at, why=plan.why)
    return r


def pair_fault(name: str) -> dict:
    plan = pair_plan(name)
    rep, side = run_peg(*plan.launch_args, hardware="kuka_rsi", timeout_s=300, during=pair_during(plan))
    return judge_pair(plan, rep, side)


ORDER = ("rsi_stray_datagrams", "rsi_ipoc_jump", "rsi_robot_restart", "rsi_robot_absent", "netft_error_bits",
         "netft_silence_then_recovery", "activate_cmd_oversize", "nan_target_flood", "absurd_target",
         "unreachable_target", "gripper_down", "netft_silent", "camera_jump", "camera_nan", "missing_peg", "stop",
         "rsi_burst", "scene_stall", "scene_error", "cold_start", "rsi_ipoc_step_1", "rsi_wrong_mode")


def _steal() -> tuple[int, int]:
    with open("/proc/stat") as fh:
        f = [int(x) for x in fh.readline().split()[1:]]
    return f[7], sum(f[:8])


DEFAULT_OUT = str(ROOT / "results" / "bench-faults.json")


def pair_summary(rows: list[dict]) -> dict[str, Any]:
    """The totals of pair rows: all handled; command-caused and missing-reply robot violations (null when any
    row's is unmeasured, never 0 for it); every row stopped within the limits."""
    def total(k):
        return sum(r[k] for r in rows) if rows and all(isinstance(r.get(k), int) for r in rows) else None
    return {"all_handled": bool(rows) and all(r["handled"] for r in rows), "pairs_handled": sum(r["handled"] for r in rows),
            "pairs_run": len(rows), "robot_limit_violations": total("robot_limit_violations"),
            "missing_reply_limit_violations": total("missing_reply_limit_violations"),
            "all_stopped_within_limits": bool(rows) and all(r["robot_stopped_within_limits"] for r in rows)}


def main_pairs(only: list[str], skip: set[str], out_path: str, merge: bool) -> int:
    """``--pairs``: one row per pair, a summary line, results/bench-faults-pairs.json."""
    try:
        names = expand_pairs(only, skip)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    rows = []
    s0, t_start = _steal(), time.monotonic()
    print(f"{'pair':<42}{'handled':<9}{'outcome':<11}{'stopped':<9}{'cmd viol':<9}{'miss viol':<10}reason / detail",
          flush=True)
    for n in names:
        t0 = time.monotonic()
        try:
            r = pair_fault(n)
        except Exception as e:  # noqa: BLE001 - a pair that breaks the bench is a row that says so
            r = row(n, False, "bench error", False, None, None, False,
                    f"{type(e).__name__}: {e} | {traceback.format_exc(limit=3)[-300:]}")
        r["wall_s"] = round(time.monotonic() - t0, 1)
        rows.append(r)
        print(f"{n:<42}{str(r['handled']):<9}{str(r['outcome']):<11}{str(r['robot_stopped_within_limits']):<9}"
              f"{str(r['robot_limit_violations']):<9}{str(r['missing_reply_limit_violations']):<10}"
              f"'{r.get('reason') or ''}' | {r['detail'][:200]}", flush=True)
    s1 = _steal()
    if merge and os.path.exists(out_path):
        with open(out_path) as fh:
            old = [r for r in (json.load(fh).get("pairs") or []) if r.get("name") not in {x["name"] for x in rows}]
        rows = sorted(old + rows, key=lambda r: PAIRS.index(r["name"]) if r.get("name") in PAIRS else len(PAIRS))
    out = {"pairs": rows, **pair_summary(rows),
           "steal_pct": round(100.0 * (s1[0] - s0[0]) / max(1, s1[1] - s0[1]), 2),
           "wall_s": round(time.monotonic() - t_start, 1), "loadavg": os.getloadavg()[0]}
    os.makedirs(os.path.dirname(out_path) or ".", exist_ok=True)
    write_json(out_path, out)
    print(f"pairs: {out['pairs_handled']}/{out['pairs_run']} handled, command-caused robot violations "
          f"{out['robot_limit_violations']}, missing-reply {out['missing_reply_limit_violations']}, all stopped "
          f"within limits {out['all_stopped_within_limits']}, wall {out['wall_s']} s -> {out_path}", flush=True)
    return 0 if out["all_handled"] else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated fault names")
    ap.add_argument("--skip", default="", help="comma-separated fault names")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--merge", action="store_true",
                    help="keep the other faults' entries of an existing --out (replace only the faults run now)")
    ap.add_argument("--pairs", action="store_true",
                    help="faults two at a time: each link fault with each device fault in one run "
                         "(results/bench-faults-pairs.json; --only/--skip take pair names)")
    ap.add_argument("--link-side", default=None, help=argparse.SUPPRESS)   # a pair's link fault (child process)
    a = ap.parse_args(argv)
    if a.link_side is not None:
        print(json.dumps(link_side(json.loads(a.link_side))), flush=True)
        return 0
    from _workspace import require_workspace
    require_workspace("bench/faults.py")
    only = [n for n in a.only.split(",") if n]
    skip = set(n for n in a.skip.split(",") if n)
    if a.pairs:
        if a.list:
            print("\n".join(PAIRS))
            return 0
        return main_pairs(only, skip, a.out if a.out != DEFAULT_OUT else str(ROOT / "results" / "bench-faults-pairs.json"),
                          a.merge)
    if a.list:
        print("\n".join(ORDER))
        return 0
    bad = [n for n in only + sorted(skip) if n not in ORDER]
    if bad:
        print(f"unknown fault(s) {bad}; known: {', '.join(ORDER)}", file=sys.stderr)
        return 2
    names = [n for n in (only or ORDER) if n not in skip]
    master: list[Master] = []

    def get_master() -> Master:
        if not master:
            master.append(Master())
        return master[0]

    table = {**launch_faults(), **cell_faults(get_master)}
    rows = []
    s0 = _steal()
    t_start = time.monotonic()
    print(f"{'fault':<30}{'handled':<9}{'stopped':<9}{'cmd viol':<9}{'miss viol':<10}{'recovered':<10}detail", flush=True)
    try:
        for n in names:
            t0 = time.monotonic()
            r = table[n]()
            r["wall_s"] = round(time.monotonic() - t0, 1)
            rows.append(r)
            print(f"{n:<30}{str(r['handled']):<9}{str(r['robot_stopped_within_limits']):<9}"
                  f"{str(r['robot_limit_violations']):<9}{str(r['missing_reply_limit_violations']):<10}"
                  f"{str(r['recovered']):<10}{r['detail'][:160]}", flush=True)
    finally:
        if master:
            master[0].close()
    s1 = _steal()
    if a.merge and os.path.exists(a.out):
        with open(a.out) as fh:
            old = [r for r in (json.load(fh).get("faults") or []) if r.get("name") not in {x["name"] for x in rows}]
        rows = sorted(old + rows, key=lambda r: ORDER.index(r["name"]) if r.get("name") in ORDER else len(ORDER))
    out = {"faults": rows, "all_handled": all(r["handled"] for r in rows),
           "robot_limit_violations": sum(r["robot_limit_violations"] or 0 for r in rows)
           if all(isinstance(r["robot_limit_violations"], int) for r in rows) else None,
           "cycle_time_with_maximal_command": getattr(cycle_time_with_maximal_command, "figures", None),
           "steal_pct": round(100.0 * (s1[0] - s0[0]) / max(1, s1[1] - s0[1]), 2),
           "wall_s": round(time.monotonic() - t_start, 1), "loadavg": os.getloadavg()[0]}
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    write_json(a.out, out)
    print(json.dumps(out))
    return 0 if out["all_handled"] else 1


if __name__ == "__main__":
    sys.exit(main())
