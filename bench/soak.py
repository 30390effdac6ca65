#!/usr/bin/env python3
"""Soak: one long-running ``smach_peg.launch sim:=true`` stack runs the peg sequence again and again.

One master, one control node (KUKA RSI driver against the RSI simulator), one set of device
simulators and drivers, one scene for the whole soak. Between runs the scene is reset by its
service (``/scene_simulator/reset_scene``: pegs back in the rack, the next draws), never by a
relaunch; the sequence is restarted by running only the ``peg_sequence`` and ``run_report`` nodes
again (``rosnode kill`` of the finished pair, then the same two nodes under the same names: their
private parameters stay on the master), so control node, hardware and devices stay up. Run 1 is
the launch's own pair.

Per run (its own ``report.json`` from run_report, judged against the scene; a run without a report,
with an invalid one or fewer than 5 pegs inserted failed): outcome, makespan, late commands and
braking replies (the RSI driver's counters, differences between the ends of two runs) per 10 000
robot cycles (the RSI simulator's cycles over the same span), the robot side's late replies and
limit violations, control-cycle compute and latency p99 (``~reset_stats`` of the control node at
each run's start), rosout messages by level, size of the logs and of report_dir.

Every ``--sample-s`` seconds and at each run's end: RSS (``/proc/<pid>/status`` VmRSS), open fds
(``/proc/<pid>/fd``) and threads of every node's process (and each node's child processes,
``<node>/<comm>``, e.g. the RSI I/O child), the master and roslaunch; kept as samples. ``fds``/``threads`` {node:
[start, end]}: start when run 1 ended (task compiled, every connection made once), end the last
sample; a node re-run per run (peg_sequence, run_report) is a new process each run, growing while
it records: its ``rss_samples`` are the ones at each run's end (``per_run_node_rss_samples``: all).

Writes results/bench-soak.json (quiet) or results/bench-soak-load.json (``--load N``: N busy
processes pinned to the CPUs, bench/cpu_load.py) through jsonfile.write_json, and prints a summary:
``minutes`` (measured, stack start to the last run's end), ``load``, ``runs``, ``failed_runs``,
``late_commands_per_10k``, ``braking_replies_per_10k``, ``robot_late_replies``,
``robot_limit_violations``, ``rss_samples`` {node: [[t_s, MB], ...]}, ``rss_growth_mb_per_h``
(least-squares fit), ``fds``, ``threads``, ``per_run`` [...], ``log_bytes``, ``report_dir_bytes``.

Usage: .venv/bin/python bench/soak.py --minutes 60 [--load 2] [--physics rules|mujoco] [--peg-set h6]
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "src"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _workspace import require_workspace  # noqa: E402
from etasl_ros_control.jsonfile import write_json  # noqa: E402

PER_RUN_NODES = ("/peg_sequence", "/run_report")
CTL, ROBOT = "/etasl_control_node", "/kuka_rsi_simulator"


# ---------------------------------------------------------------- /proc sampling (no ROS)
def proc_sample(pid: int) -> tuple[float, int, int] | None:
    """(RSS [MB], open fds, threads) of process ``pid`` from /proc, None when it is gone."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            st = dict(line.split(":", 1) for line in fh if ":" in line)
        rss_mb = int(st["VmRSS"].split()[0]) / 1024.0
        return rss_mb, len(os.listdir(f"/proc/{pid}/fd")), int(st["Threads"])
    except (OSError, KeyError, ValueError):
        return None


def child_pids(pid: int) -> list[int]:
    """Direct children of ``pid`` (every thread's ``children`` list)."""
    out = []
    for f in glob.glob(f"/proc/{pid}/task/*/children"):
        try:
            with open(f) as fh:
                out += [int(x) for x in fh.read().split()]
        except (OSError, ValueError):
            pass
    return sorted(set(out))


def _comm(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/comm") as fh:
            return fh.read().strip() or "child"
    except OSError:
        return "child"


def fit_mb_per_h(samples: list) -> float | None:
    """Least-squares slope of [[t_s, MB], ...] in MB per hour (None under 3 samples or no time spread)."""
    pts = [(t, m) for t, m in samples if isinstance(t, (int, float)) and isinstance(m, (int, float))]
    if len(pts) < 3:
        return None
    n = len(pts)
    mt, mm = sum(t for t, _ in pts) / n, sum(m for _, m in pts) / n
    den = sum((t - mt) ** 2 for t, _ in pts)
    return None if den == 0 else 3600.0 * sum((t - mt) * (m - mm) for t, m in pts) / den


def dir_bytes(path: str) -> int:
    """Bytes of every file under ``path`` (0 when it does not exist)."""
    total = 0
    for base, _, files in os.walk(path):
        for f in files:
            try:
                total += os.path.getsize(os.path.join(base, f))
            except OSError:
                pass
    return total


class Sampler:
    """Samples of every process of the stack: {name: [[t_s, MB, fds, threads], ...]}, t from the soak's start."""

    def __init__(self, t0: float):
        self.t0 = t0
        self.samples: dict[str, list] = {}
        self.pids: dict[str, int] = {}
        self.lock = threading.Lock()

    def sample(self, named_pids: dict[str, int]) -> float:
        """One sample of every process in ``named_pids`` and its children; the sample's t [s]."""
        t = round(time.monotonic() - self.t0, 2)
        procs = dict(named_pids)
        for name, pid in named_pids.items():
            if name == "roslaunch":
                continue                   # its children are the nodes, sampled under their names
            seen: dict[str, int] = {}
            for c in child_pids(pid):      # named by command (a stable name while pids change)
                comm = _comm(c)
                seen[comm] = seen.get(comm, 0) + 1
                procs[f"{name}/{comm}" + (f"#{seen[comm]}" if seen[comm] > 1 else "")] = c
        with self.lock:
            for name, pid in procs.items():
                s = proc_sample(pid)
                if s is not None:
                    self.samples.setdefault(name, []).append([t, round(s[0], 3), s[1], s[2]])
                    self.pids[name] = pid
        return t

    def start_end(self, col: int, since_t: float) -> dict[str, list]:
        """{name: [value at the first sample at or after ``since_t``, value at the last sample]}."""
        out = {}
        with self.lock:
            for name, rows in self.samples.items():
                warm = [r for r in rows if r[0] >= since_t] or rows[-1:]
                out[name] = [warm[0][col], rows[-1][col]]
        return out


# ---------------------------------------------------------------- ROS side of the soak
class Stack:
    """The one smach_peg.launch of the soak and the soak's own rospy node on its master."""

    def __init__(self, tmp: str, physics: str, peg_set: str):
        from etasl_ros_control.launching import free_port, isolated_ros_env
        self.tmp, self.port = tmp, free_port()
        self.report_dir = os.path.join(tmp, "reports")
        self.env = isolated_ros_env(self.port, os.path.join(tmp, "ros"))
        self.launch_log = open(os.path.join(tmp, "launch.log"), "w")
        self.seq_log = open(os.path.join(tmp, "per_run_nodes.log"), "w")
        args = ["sim:=true", "exit_on_done:=false", f"physics:={physics}", f"peg_set:={peg_set}",
                f"report_dir:={self.report_dir}", f"gripper_port:={free_port()}",
                f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
        self.launch = subprocess.Popen(["roslaunch", "-p", str(self.port), "etasl_ros_control", "smach_peg.launch",
                                        *args], env=self.env, stdout=self.launch_log, stderr=subprocess.STDOUT,
                                       start_new_session=True)
        self.per_run: list[subprocess.Popen] = []
        self.rosout: list[tuple[float, int]] = []        # (monotonic time, level) of every /rosout_agg message
        self._init_node()

    def _init_node(self) -> None:
        os.environ.update({k: self.env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME", "ROS_LOG_DIR")})
        import rosgraph
        end = time.monotonic() + 60
        while not rosgraph.Master("/soak").is_online():
            if time.monotonic() > end or self.launch.poll() is not None:
                raise SystemExit(f"soak: no master on port {self.port} (see {self.launch_log.name})")
            time.sleep(0.2)
        import rospy
        from rosgraph_msgs.msg import Log
        rospy.init_node("soak", anonymous=True, disable_signals=True)
        self._sub = rospy.Subscriber("/rosout_agg", Log, lambda m: self.rosout.append((time.monotonic(), m.level)),
                                     queue_size=200)

    def node_pids(self) -> dict[str, int]:
        """{node name: pid} of every node on the master but the soak's own, plus roslaunch itself."""
        import xmlrpc.client

        import rosgraph
        import rospy
        m = rosgraph.Master(rospy.get_name())
        out = {"roslaunch": self.launch.pid}
        try:
            pubs, subs, srvs = m.getSystemState()
        except Exception:  # noqa: BLE001 - a master that does not answer: nothing sampled this time
            return out
        names = {n for _, ns in pubs + subs + srvs for n in ns if not n.startswith("/soak")}
        for n in sorted(names):
            try:
                code, _, pid = xmlrpc.client.ServerProxy(m.lookupNode(n)).getPid("/soak")
                if code == 1:
                    out[n] = int(pid)
            except Exception:  # noqa: BLE001 - a node that just ended
                pass
        try:
            code, _, pid = xmlrpc.client.ServerProxy(self.env["ROS_MASTER_URI"]).getPid("/soak")
            if code == 1:
                out["master"] = int(pid)
        except Exception:  # noqa: BLE001
            pass
        return out

    def trigger(self, service: str, timeout_s: float = 5.0) -> tuple[bool, str]:
        """Call a std_srvs/Trigger service: (success, message); (False, why) when it could not be called."""
        import rospy
        from std_srvs.srv import Trigger
        try:
            rospy.wait_for_service(service, timeout=timeout_s)
            r = rospy.ServiceProxy(service, Trigger)()
            return bool(r.success), r.message
        except (rospy.ROSException, rospy.ServiceException) as e:
            return False, f"{service}: {e}"

    def counters(self) -> tuple[dict | None, dict | None]:
        """(the control node's ~report, the RSI simulator's ~stats) as JSON objects (None: no answer)."""
        out = []
        for srv in (f"{CTL}/report", f"{ROBOT}/stats"):
            ok, msg = self.trigger(srv)
            try:
                out.append(json.loads(msg) if ok else None)
            except ValueError:
                out.append(None)
        return out[0], out[1]

    def restart_sequence(self) -> None:
        """End the finished peg_sequence + run_report pair and start it again (same names, same params)."""
        import rosnode
        import rosgraph
        rosnode.kill_nodes(list(PER_RUN_NODES))
        for p in self.per_run:
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(5)
        self.per_run = []
        end = time.monotonic() + 15
        master = rosgraph.Master("/soak")
        while time.monotonic() < end:      # both unregistered before their successors register
            try:
                alive = [n for n in PER_RUN_NODES if _registered(master, n)]
            except Exception:  # noqa: BLE001
                alive = []
            if not alive:
                break
            time.sleep(0.1)
        for n in PER_RUN_NODES:
            exe = n.strip("/")
            self.per_run.append(subprocess.Popen(["rosrun", "etasl_ros_control", exe, f"__name:={exe}"],
                                                 env=self.env, stdout=self.seq_log, stderr=subprocess.STDOUT,
                                                 start_new_session=True))

    def close(self) -> None:
        from etasl_ros_control.launching import stop_process_group
        import rospy
        rospy.signal_shutdown("soak done")
        for p in self.per_run:
            stop_process_group(p, 10.0)
        stop_process_group(self.launch, 30.0)
        self.launch_log.close()
        self.seq_log.close()


def _registered(master, node: str) -> bool:
    try:
        master.lookupNode(node)
        return True
    except Exception:  # noqa: BLE001 - rosgraph raises MasterError for an unknown node
        return False


# ---------------------------------------------------------------- one run
def _hw(ctl: dict | None) -> dict:
    hw = (ctl or {}).get("hw_counters")
    return hw if isinstance(hw, dict) else {}


def _diff(after: dict, before: dict, key: str) -> int | None:
    a, b = after.get(key), before.get(key, 0)
    return a - b if isinstance(a, int) and isinstance(b, int) else None


def _per_10k(n: int | None, cycles: int | None) -> float | None:
    return None if n is None or not cycles else 1e4 * n / cycles


def wait_report(report_dir: str, n_before: int, timeout_s: float, stack: Stack) -> dict | None:
    """The next run's report.json (the first one after ``n_before`` reports), None after ``timeout_s``."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and stack.launch.poll() is None:
        reps = sorted(glob.glob(os.path.join(report_dir, "*", "report.json")))
        if len(reps) > n_before:
            time.sleep(0.5)                        # written atomically? give the plots a moment too
            try:
                return json.loads(open(reps[n_before]).read())
            except (OSError, ValueError):
                pass
        time.sleep(0.5)
    return None


def judge(rep: dict | None, n_pegs: int = 5) -> tuple[bool, str]:
    """A run's success as the report (the scene's judgement) says; (ok, why not)."""
    from etasl_ros_control.report import validate_report
    if rep is None:
        return False, "no report (timed out)"
    problems = validate_report(rep)
    pegs = rep.get("pegs") or []
    if problems:
        return False, "invalid report: " + "; ".join(problems[:3])
    if rep.get("outcome") != "succeeded":
        return False, f"{rep.get('outcome')}: {rep.get('reason', '')}"
    if len(pegs) != n_pegs or not all(p.get("inserted") is True for p in pegs):
        return False, f"scene: {sum(p.get('inserted') is True for p in pegs)} of {n_pegs} inserted"
    return True, ""


def run_figures(k: int, rep, prev: tuple, now: tuple, rosout: list, t_run: tuple) -> dict:
    """One run's row: outcome, counters over the run (ends of two runs), p99s, rosout by level."""
    ok, why = judge(rep)
    (ctl0, rob0), (ctl1, rob1) = prev, now
    hw0, hw1 = _hw(ctl0), _hw(ctl1)
    r0, r1 = rob0 or {}, rob1 or {}
    cycles = _diff(r1, r0, "cycles") if rob1 else None
    late = _diff(hw1, hw0, "late_commands") if hw1 else None
    brk = None
    if hw1:
        b, e = _diff(hw1, hw0, "braking_replies"), _diff(hw1, hw0, "error_state_replies")
        brk = None if b is None or e is None else b + e
    levels = {1: "debug", 2: "info", 4: "warn", 8: "error", 16: "fatal"}
    msgs = [lv for t, lv in rosout if t_run[0] <= t < t_run[1]]
    return {"run": k, "succeeded": ok, "why_failed": why or None,
            "outcome": (rep or {}).get("outcome"), "inserted": (rep or {}).get("inserted"),
            "makespan_s": (rep or {}).get("makespan_s"), "wall_s": round(t_run[1] - t_run[0], 2),
            "robot_cycles": cycles, "late_commands": late, "braking_replies": brk,
            "late_commands_per_10k": _per_10k(late, cycles), "braking_replies_per_10k": _per_10k(brk, cycles),
            "robot_late_replies": _diff(r1, r0, "host_missed") if rob1 else None,
            "robot_limit_violations": _diff(r1, r0, "limit_violations") if rob1 else None,
            "cycle_compute_p99_ms": (ctl1 or {}).get("compute_p99_ms"),
            "cycle_latency_p99_ms": (ctl1 or {}).get("latency_p99_ms"),
            "missed_cycles": (ctl1 or {}).get("missed_cycles"),
            "rosout": {"total": len(msgs), **{name: msgs.count(lv) for lv, name in levels.items()}}}


# ---------------------------------------------------------------- the soak
def soak(minutes: float, physics: str, peg_set: str, sample_s: float, run_timeout_s: float, keep: str) -> dict:
    tmp = tempfile.mkdtemp(prefix="bench_soak_")
    t0 = time.monotonic()
    stack = Stack(tmp, physics, peg_set)
    sampler = Sampler(t0)
    stop = threading.Event()

    def sample_loop():
        while not stop.wait(sample_s):
            sampler.sample(stack.node_pids())
    th = threading.Thread(target=sample_loop, name="sampler", daemon=True)
    th.start()
    rows, prev, warm_t = [], (None, None), None
    try:
        k = 0
        while True:
            k += 1
            t_start = time.monotonic()
            # run 1: the launch's own pair (the task may compile first); later runs: the pair again
            rep = wait_report(stack.report_dir, k - 1, run_timeout_s + (600.0 if k == 1 else 0.0), stack)
            t_end = time.monotonic()
            now = stack.counters()
            row_t = sampler.sample(stack.node_pids())
            row = run_figures(k, rep, prev, now, stack.rosout, (t_start, t_end))
            # the ROS logs (ROS_LOG_DIR) and the launch's and per-run nodes' console output
            row["log_bytes"] = dir_bytes(tmp) - dir_bytes(stack.report_dir)
            row["report_dir_bytes"] = dir_bytes(stack.report_dir)
            row["sample_t_s"] = row_t
            rows.append(row)
            prev = now
            warm_t = warm_t if warm_t is not None else round(t_end - t0, 2)
            _print_row(row)
            if stack.launch.poll() is not None:
                print(f"soak: the launch ended (exit {stack.launch.returncode}); see {stack.launch_log.name}")
                break
            if t_end - t0 >= minutes * 60.0:
                break
            row["between_runs"] = between_runs(stack, row["succeeded"])
    finally:
        stop.set()
        th.join(sample_s + 5)
        wall = time.monotonic() - t0
        stack.close()
    out = summarise(rows, sampler, warm_t, wall, tmp, stack.report_dir)
    if keep:
        shutil.copytree(tmp, keep, dirs_exist_ok=True)
    shutil.rmtree(tmp, ignore_errors=True)
    return out


def between_runs(stack: Stack, last_ok: bool) -> dict:
    """Prepare the next run on the same stack: (after a failure) scene restart and robot resume,
    control-cycle statistics reset, scene reset, the sequence + report pair again."""
    done = {}
    if not last_ok:
        done["scene_restart"] = stack.trigger("/scene_simulator/restart")
        done["resume"] = stack.trigger(f"{CTL}/resume")
    done["reset_stats"] = stack.trigger(f"{CTL}/reset_stats")
    done["reset_scene"] = stack.trigger("/scene_simulator/reset_scene")
    stack.restart_sequence()
    return {k: {"success": v[0], "message": v[1][:200]} for k, v in done.items()}


def _print_row(r: dict) -> None:
    def f(v, spec=".2f"):
        return "null" if v is None else format(v, spec)
    print(f"run {r['run']:3d}: {'ok  ' if r['succeeded'] else 'FAIL'} makespan {f(r['makespan_s'])} s "
          f"cycles {r['robot_cycles']} late {r['late_commands']} braking {r['braking_replies']} robot-late "
          f"{r['robot_late_replies']} violations {r['robot_limit_violations']} p99 compute "
          f"{f(r['cycle_compute_p99_ms'], '.3f')} latency {f(r['cycle_latency_p99_ms'], '.3f')} ms rosout "
          f"{r['rosout']['total']} logs {r['log_bytes']} B reports {r['report_dir_bytes']} B"
          + (f" ({r['why_failed']})" if r["why_failed"] else ""), flush=True)


def _total(rows: list, key: str) -> int | None:
    """Sum over the runs; None when any run did not measure it (null is never 0)."""
    vals = [r.get(key) for r in rows]
    return None if not vals or any(not isinstance(v, int) for v in vals) else sum(vals)


def summarise(rows: list, sampler: Sampler, warm_t, wall_s: float, tmp: str, report_dir: str) -> dict:
    cycles, late, brk = _total(rows, "robot_cycles"), _total(rows, "late_commands"), _total(rows, "braking_replies")
    # a node re-run per run is a new process every run, growing while it records: its samples are the one
    # taken at each run's end (does a run end bigger than the one before?); the whole series is kept apart
    ends = {r["sample_t_s"] for r in rows}
    rss = {n: [[r[0], r[1]] for r in v if n not in PER_RUN_NODES or r[0] in ends]
           for n, v in sampler.samples.items()}
    return {
        "minutes": round(wall_s / 60.0, 2), "runs": len(rows),
        "failed_runs": sum(not r["succeeded"] for r in rows),
        "success_rate": (sum(r["succeeded"] for r in rows) / len(rows)) if rows else None,
        "robot_cycles": cycles, "late_commands": late, "braking_replies": brk,
        "late_commands_per_10k": _per_10k(late, cycles), "braking_replies_per_10k": _per_10k(brk, cycles),
        "robot_late_replies": _total(rows, "robot_late_replies"),
        "robot_limit_violations": _total(rows, "robot_limit_violations"),
        "cycle_compute_p99_ms_by_run": [r["cycle_compute_p99_ms"] for r in rows],
        "cycle_latency_p99_ms_by_run": [r["cycle_latency_p99_ms"] for r in rows],
        "rss_samples": rss,
        "rss_growth_mb_per_h": {n: fit_mb_per_h(v) for n, v in rss.items()},
        "per_run_node_rss_samples": {n: [[r[0], r[1]] for r in sampler.samples.get(n, [])] for n in PER_RUN_NODES},
        "fds": sampler.start_end(2, warm_t or 0.0), "threads": sampler.start_end(3, warm_t or 0.0),
        "fd_thread_samples": {n: [[r[0], r[2], r[3]] for r in v] for n, v in sampler.samples.items()},
        "warm_t_s": warm_t,
        "pids": dict(sampler.pids),
        "log_bytes": rows[-1]["log_bytes"] if rows else None,
        "report_dir_bytes": rows[-1]["report_dir_bytes"] if rows else None,
        "log_bytes_by_run": [r["log_bytes"] for r in rows],
        "report_dir_bytes_by_run": [r["report_dir_bytes"] for r in rows],
        "rosout_by_run": [r["rosout"] for r in rows],
        "per_run": rows,
        "restart": "per run: rosnode kill /peg_sequence /run_report, /scene_simulator/reset_scene, "
                   "/etasl_control_node/reset_stats, the same two nodes again (rosrun, same names and params)",
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, required=True, help="soak length (a run started is finished)")
    ap.add_argument("--load", type=int, default=0, help="busy processes beside the stack (bench/cpu_load.py)")
    ap.add_argument("--physics", choices=("rules", "mujoco"), default="rules")
    ap.add_argument("--peg-set", default="h6")
    ap.add_argument("--sample-s", type=float, default=10.0, help="[s] between process samples")
    ap.add_argument("--run-timeout", type=float, default=150.0, help="[s] wall per run (run 1: + 600 for a compile)")
    ap.add_argument("--keep", default="", help="copy the soak's logs and reports here")
    ap.add_argument("--out", default="", help="result file (default results/bench-soak[-load].json)")
    a = ap.parse_args(argv)
    if a.minutes <= 0 or a.load < 0 or a.sample_s <= 0:
        ap.error("--minutes and --sample-s must be > 0, --load >= 0")
    require_workspace("bench/soak.py")
    # SIGTERM (kill, a CI timeout) ends the soak like Ctrl-C: the finally in soak() shuts the stack down
    # (a killed soak left its whole launch running at 250 Hz beside the next one)
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    from cpu_load import CpuLoad, load_cpus
    with CpuLoad(load_cpus(a.load, max(os.sched_getaffinity(0)))) as load:
        policies = load.policies()
        out = soak(a.minutes, a.physics, a.peg_set, a.sample_s, a.run_timeout, a.keep)
    out = {"minutes": out.pop("minutes"), "minutes_requested": a.minutes, "load": a.load, "load_policies": policies,
           "physics": a.physics, "peg_set": a.peg_set, "sample_s": a.sample_s, **out}
    path = a.out or os.path.join(ROOT, "results", "bench-soak-load.json" if a.load else "bench-soak.json")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    write_json(path, out)
    print_summary(out, path)


def print_summary(d: dict, path: str) -> None:
    g = {k: v for k, v in d["rss_growth_mb_per_h"].items() if v is not None}
    worst = max(g.items(), key=lambda kv: kv[1]) if g else None
    grow = [n for n, (a, b) in {**d["fds"], **{k + " (threads)": v for k, v in d["threads"].items()}}.items()
            if b > a + 2]
    print(f"soak {d['minutes']} min (load {d['load']}, {d['physics']}): {d['runs']} runs, failed {d['failed_runs']}, "
          f"late commands {d['late_commands_per_10k']}/10k, braking {d['braking_replies_per_10k']}/10k, "
          f"robot-late {d['robot_late_replies']}, robot violations {d['robot_limit_violations']}, worst RSS growth "
          f"{worst and f'{worst[0]} {worst[1]:.1f} MB/h'}, growing fds/threads {grow or 'none'}, logs "
          f"{d['log_bytes']} B, report_dir {d['report_dir_bytes']} B -> {path}", flush=True)


if __name__ == "__main__":
    main()
