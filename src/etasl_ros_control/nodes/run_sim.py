"""``make sim``: the full simulated peg-in-hole job, headless, with its result printed.

Runs ``roslaunch etasl_ros_control smach_peg.launch sim:=true`` with the launch's
default ``hardware:=kuka_rsi``: the RSI simulator plays the KR C4 behind the real
KUKA RSI driver (``SIM_ARGS="hardware:=integrator"`` runs the simulated axes inside
the control node instead), on its own ROS master (a free port, so it never disturbs
a running system) with ``exit_on_done:=true latest:=sim-latest``, then prints the
summary of ``results/sim-latest/report.json``. Extra ``name:=value`` arguments go
to the launch (e.g. ``make sim SIM_ARGS="peg_set:=d9 seed:=3"``).

Exit code 0 when all pegs were inserted, 1 otherwise, 2 when the launch failed.
"""
from __future__ import annotations

import json
import os
import sys

from ..launching import free_port, isolated_ros_env, run_launch

# the real checkout (the workspace reaches this file through links)
PKG = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__)))))
REPORT = os.path.join(PKG, "results", "sim-latest", "report.json")


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    timeout_s = 300.0
    for a in list(args):
        if a.startswith("--timeout="):
            timeout_s = float(a.split("=", 1)[1])
            args.remove(a)
    port = free_port()
    env = isolated_ros_env(port)
    if os.path.exists(REPORT):
        os.remove(REPORT)
    # hardware: the launch's default (kuka_rsi: the real driver against the RSI simulator)
    defaults = {"sim": "true", "exit_on_done": "true", "latest": "sim-latest",
                "rt_priority": "30", "report_dir": os.path.join(PKG, "results")}
    given = {a.split(":=", 1)[0] for a in args if ":=" in a}
    launch_args = [f"{k}:={v}" for k, v in defaults.items() if k not in given] + args
    print("[make sim] roslaunch -p %d etasl_ros_control smach_peg.launch %s" % (port, " ".join(launch_args)),
          flush=True)
    try:
        if run_launch("smach_peg.launch", launch_args, port, env, timeout_s, quiet=False) is None:
            print(f"[make sim] timeout after {timeout_s:.0f} s: the launch was stopped", flush=True)
    except KeyboardInterrupt:
        pass
    if not os.path.exists(REPORT):
        print("[make sim] no report written: the run did not finish (see the log above)")
        return 2
    with open(REPORT) as fh:
        rep = json.load(fh)
    pegs = rep.get("pegs", [])
    ok = sum(1 for p in pegs if p.get("inserted") is True)
    def f(v, spec):
        return format(v, spec) if isinstance(v, (int, float)) else "-"
    print("\n=== peg-in-hole (simulated) ===")
    print(f"  outcome: {rep.get('outcome')} {rep.get('reason', '')}")
    for i, p in enumerate(pegs, 1):
        print(f"  peg {i}: inserted={p.get('inserted')} time {f(p.get('time_s'), '.1f')} s, "
              f"lateral {f(p.get('lateral_error_mm'), '.4f')} mm, depth {f(p.get('depth_error_mm'), '.4f')} mm, "
              f"max force {f(p.get('max_force_n'), '.1f')} N, retries {p.get('retries')}")
    mk, lb = rep.get("makespan_s"), rep.get("lower_bound_s")
    ratio = mk / lb if isinstance(mk, (int, float)) and lb else None
    print(f"  inserted {ok}/{len(pegs)}; makespan {f(mk, '.1f')} s (lower bound {f(lb, '.1f')} s, "
          f"ratio {f(ratio, '.2f')}); "
          f"limit violations {rep.get('limit_violations')}, saturation events {rep.get('saturation_events')}, "
          f"late RSI replies {rep.get('late_rsi_replies')} (counted by the {rep.get('late_rsi_replies_source')}; "
          f"host clock {rep.get('host_late_replies')})")
    print(f"  report: {REPORT}")
    return 0 if pegs and ok == len(pegs) else 1
