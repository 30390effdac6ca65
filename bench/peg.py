#!/usr/bin/env python3
"""Peg-in-hole benchmark: 3 peg sets x 10 seeds with camera noise, once per set without.

Runs the OFFLINE harness (etasl_ros_control.sequence.offline: the task in the
in-process TaskSolver at 250 Hz, the hardware-side saturation, the scene model
for grasp/contact/forces, the sequence logic with 0.57 s gripper actions);
the full ROS launch is measured by `make sim` / the rostest. Prints one line per
run and, as its last line, a JSON object (also written to results/bench-peg.json):
runs, success_rate, makespan_max_s, lb_ratio_max, lateral_error_max_mm and
depth_error_max_mm (noise off), late_rsi_replies, limit_violations.

Usage: .venv/bin/python bench/peg.py [--seeds 10] [--sets loose,d9,h6]
"""
import argparse
import json
import os
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "src"))

from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--sets", default="loose,d9,h6")
    a = ap.parse_args()
    print("harness: offline (in-process TaskSolver + SceneSim + sequence logic, no ROS)", flush=True)
    solver, limits = make_solver({"n_pegs": 5})
    runs, ok, mk, lbr, lat_off, dep_off, late, viol, sat = 0, 0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0
    t0 = time.perf_counter()
    for peg_set in a.sets.split(","):
        cases = [(s, True) for s in range(1, a.seeds + 1)] + [(1, False)]
        for seed, noise in cases:
            run = OfflinePegRun(OfflineConfig(peg_set=peg_set, seed=seed, noise=noise, record=False), solver, limits)
            r = run.run()
            runs += 1
            ok += int(r["succeeded"])
            mk = max(mk, r["makespan_s"])
            lbr = max(lbr, r["lb_ratio"] or 0.0)
            late += r["late_rsi_replies"]
            viol += r["limit_violations"]
            sat += r["saturation_events"]
            lats = [p["lateral_error_mm"] or 0.0 for p in r["pegs"]]
            deps = [p["depth_error_mm"] or 0.0 for p in r["pegs"]]
            if not noise:
                lat_off = max(lat_off, *lats)
                dep_off = max(dep_off, *deps)
            print(f"{peg_set:5s} seed {seed:2d} noise {'on ' if noise else 'off'}: "
                  f"{'ok ' if r['succeeded'] else 'FAIL'} inserted {sum(p['inserted'] for p in r['pegs'])}/5 "
                  f"makespan {r['makespan_s']:.2f} s lb {r['lower_bound_s']:.2f} s ratio {r['lb_ratio']:.3f} "
                  f"retries {sum(p['retries'] for p in r['pegs'])} lateral max {max(lats):.4f} mm "
                  f"depth max {max(deps):.4f} mm {r['abort_reason']}", flush=True)
    out = {"harness": "offline", "runs": runs, "success_rate": ok / runs if runs else 0.0,
           "makespan_max_s": mk, "lb_ratio_max": lbr, "lateral_error_max_mm": lat_off,
           "depth_error_max_mm": dep_off, "late_rsi_replies": late, "limit_violations": viol,
           "saturation_events": sat, "wall_s": time.perf_counter() - t0}
    os.makedirs(os.path.join(ROOT, "results"), exist_ok=True)
    with open(os.path.join(ROOT, "results", "bench-peg.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
