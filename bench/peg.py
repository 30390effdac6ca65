#!/usr/bin/env python3
"""Peg-in-hole benchmark: 3 peg sets x 10 seeds with camera noise, once per set without.

Two harnesses:

* ``--harness launch`` (default; ~33 s per run, ~18 min for all 33): every run is the
  whole ``smach_peg.launch sim:=true`` (real KUKA RSI driver against the RSI simulator,
  device simulators and drivers, scene, SMACH sequence, run report) on its own
  master, exactly what ``make sim`` runs; the figures come from each run's report.json.
  ``--hardware integrator`` swaps the robot for the in-process simulated axes.
* ``--harness offline`` (~2 min): the task in the in-process TaskSolver at 250 Hz,
  the hardware-side saturation, the scene model for grasp/contact/forces, the
  sequence logic with 0.57 s gripper actions (etasl_ros_control.sequence.offline).
  There is no RSI in it: ``late_rsi_replies`` is null (not measured).

The launch harness keeps each run's report.json in results/bench-peg-runs/. Prints one
line per run and, as its last line, a JSON object (also written to
results/bench-peg.json): harness, runs, success_rate, makespan_max_s, lb_ratio_max,
lateral_error_max_mm and depth_error_max_mm (noise off), late_rsi_replies (as the
robot counts them, see run_report.late_rsi_replies), host_late_replies (the host's own
clock, including stalls of the virtual machine that froze the simulated robot too),
limit_violations, saturation_events, and (launch) steal_pct_max/mean: the share of CPU time
the hypervisor took from this VM during each run (/proc/stat), to read the timing figures by.

Usage: .venv/bin/python bench/peg.py [--harness offline|launch] [--seeds 10] [--sets loose,d9,h6]
"""
import argparse
import json
import os
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "src"))



def _cpu_jiffies() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs from /proc/stat (0, 0 where there is none)."""
    try:
        with open("/proc/stat") as fh:
            f = [int(x) for x in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (f[7] if len(f) > 7 else 0), sum(f[:8])


def _offline_runs(sets, seeds):
    """(peg_set, seed, noise, result) per run of the offline harness."""
    from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver
    solver, limits = make_solver({"n_pegs": 5})
    for peg_set in sets:
        for seed, noise in [(s, True) for s in range(1, seeds + 1)] + [(1, False)]:
            run = OfflinePegRun(OfflineConfig(peg_set=peg_set, seed=seed, noise=noise, record=False), solver, limits)
            r = run.run()
            yield peg_set, seed, noise, dict(r, abort_reason=r.get("abort_reason", ""))


def _launch_runs(sets, seeds, hardware):
    """(peg_set, seed, noise, result) per run of the whole smach_peg.launch (its report.json)."""
    import socket
    import tempfile
    from pathlib import Path

    from etasl_ros_control.launching import free_port, isolated_ros_env, run_launch
    for peg_set in sets:
        for seed, noise in [(s, True) for s in range(1, seeds + 1)] + [(1, False)]:
            with tempfile.TemporaryDirectory(prefix="bench_peg_") as tmp:
                port = free_port()
                args = ["sim:=true", f"hardware:={hardware}", f"peg_set:={peg_set}", f"seed:={seed}",
                        f"noise:={str(noise).lower()}", "exit_on_done:=true", "rt_priority:=30",
                        f"report_dir:={tmp}/results", f"gripper_port:={free_port()}",
                        f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
                st0, tot0 = _cpu_jiffies()
                run_launch("smach_peg.launch", args, port, isolated_ros_env(port, f"{tmp}/ros"), timeout_s=240)
                st1, tot1 = _cpu_jiffies()
                # time the hypervisor did not run this VM's CPUs while it wanted them, % of all CPU time
                steal = 100.0 * (st1 - st0) / (tot1 - tot0) if tot1 > tot0 else 0.0
                reports = sorted(Path(tmp, "results").glob("*/report.json"))
                if not reports:
                    yield peg_set, seed, noise, None
                    continue
                rep = json.loads(reports[-1].read_text())
            # keep each run's report for a look at its late events and counters afterwards
            keep = Path(ROOT, "results", "bench-peg-runs")
            keep.mkdir(parents=True, exist_ok=True)
            (keep / f"{peg_set}-seed{seed}-noise-{'on' if noise else 'off'}.json").write_text(json.dumps(rep))
            pegs = rep.get("pegs", [])
            yield peg_set, seed, noise, {
                "succeeded": rep.get("outcome") == "succeeded" and len(pegs) == 5
                and all(p.get("inserted") is True for p in pegs),
                "pegs": pegs, "makespan_s": rep.get("makespan_s") or 0.0,
                "lower_bound_s": rep.get("lower_bound_s") or 0.0, "lb_ratio": rep.get("lb_ratio") or 0.0,
                "late_rsi_replies": int(rep.get("late_rsi_replies") or 0),
                "late_rsi_replies_source": rep.get("late_rsi_replies_source"),
                "host_late_replies": int(rep.get("host_late_replies") or 0),
                "limit_violations": int(rep.get("limit_violations") or 0),
                "saturation_events": int(rep.get("saturation_events") or 0),
                "abort_reason": rep.get("reason", ""), "steal_pct": steal}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--harness", choices=("offline", "launch"), default="launch")
    ap.add_argument("--hardware", choices=("kuka_rsi", "integrator"), default="kuka_rsi",
                    help="launch harness: the robot behind the launch")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--sets", default="loose,d9,h6")
    a = ap.parse_args()
    sets = a.sets.split(",")
    if a.harness == "offline":
        print("harness: offline (in-process TaskSolver + SceneSim + sequence logic, no ROS)", flush=True)
        results = _offline_runs(sets, a.seeds)
        harness = "offline"
    else:
        print(f"harness: launch (smach_peg.launch sim:=true hardware:={a.hardware}, one master per run)", flush=True)
        results = _launch_runs(sets, a.seeds, a.hardware)
        harness = f"launch ({a.hardware})"
    runs, ok, mk, lbr, lat_off, dep_off, late, viol, sat, host_late = 0, 0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0
    sources = set()
    steals = []
    t0 = time.perf_counter()
    for peg_set, seed, noise, r in results:
        runs += 1
        if r is None:
            print(f"{peg_set:5s} seed {seed:2d} noise {'on ' if noise else 'off'}: FAIL no report", flush=True)
            continue
        ok += int(r["succeeded"])
        mk = max(mk, r["makespan_s"])
        lbr = max(lbr, r["lb_ratio"] or 0.0)
        late += r["late_rsi_replies"]
        host_late += r.get("host_late_replies", 0)
        sources.add(r.get("late_rsi_replies_source"))
        if "steal_pct" in r:
            steals.append(r["steal_pct"])
        viol += r["limit_violations"]
        sat += r["saturation_events"]
        lats = [p.get("lateral_error_mm") or 0.0 for p in r["pegs"]] or [0.0]
        deps = [p.get("depth_error_mm") or 0.0 for p in r["pegs"]] or [0.0]
        if not noise:
            lat_off = max(lat_off, *lats)
            dep_off = max(dep_off, *deps)
        print(f"{peg_set:5s} seed {seed:2d} noise {'on ' if noise else 'off'}: "
              f"{'ok ' if r['succeeded'] else 'FAIL'} inserted {sum(bool(p.get('inserted')) for p in r['pegs'])}/5 "
              f"makespan {r['makespan_s']:.2f} s lb {r['lower_bound_s']:.2f} s ratio {r['lb_ratio'] or 0.0:.3f} "
              f"retries {sum(p.get('retries') or 0 for p in r['pegs'])} lateral max {max(lats):.4f} mm "
              f"depth max {max(deps):.4f} mm late {r['late_rsi_replies']} (host {r.get('host_late_replies', '-')}) violations {r['limit_violations']} "
              f"{'steal %.0f %% ' % r['steal_pct'] if 'steal_pct' in r else ''}{r['abort_reason']}", flush=True)
    out = {"harness": harness, "runs": runs, "success_rate": ok / runs if runs else 0.0,
           "makespan_max_s": mk, "lb_ratio_max": lbr, "lateral_error_max_mm": lat_off,
           "depth_error_max_mm": dep_off,
           "late_rsi_replies": late if harness != "offline" else None,
           "late_rsi_replies_source": ",".join(sorted(str(x) for x in sources)) if harness != "offline" else None,
           "host_late_replies": host_late if harness != "offline" else None, "limit_violations": viol,
           "saturation_events": sat, "wall_s": time.perf_counter() - t0,
           # VM steal per run [%]: timing figures (makespan, late replies) degrade with it
           "steal_pct_max": max(steals) if steals else None,
           "steal_pct_mean": sum(steals) / len(steals) if steals else None}
    os.makedirs(os.path.join(ROOT, "results"), exist_ok=True)
    with open(os.path.join(ROOT, "results", "bench-peg.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
