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
  There is no RSI in it: its RSI figures are null and not applicable.

The launch harness keeps each run's report.json in results/bench-peg-runs/. Prints per run
one line (outcome, makespan, bound, errors, steal) and one with every headline figure of
its report and where it came from (``[source]``, ``[n/a]``: not applicable to the harness,
``[UNMEASURED]``: should have been there), and, as its last line, a JSON object (also
written to results/bench-peg.json): harness, runs, success_rate (a run without a report,
or with an invalid one, counts as failed), runs_without_report, invalid_reports,
makespan_max_s, lb_ratio_max, lb_blended_ratio_max / lb_blended_ratio_min and cycle_time_by_set
(bench/peg_cycle.py: makespan, both bounds and ratios, the time per category and stage; a table and
results/bench-peg-cycle.png), lateral_error_max_mm and depth_error_max_mm (noise off), per
headline figure the sum over the runs that measured it and ``<figure>_runs_without`` (runs
where it was null: nothing null is read as 0), ``sources``, and (launch) steal_pct_max/mean:
the share of CPU time the hypervisor took from this VM during each run (/proc/stat), to read
the timing figures by; ``per_run`` (late commands and steal, all CPUs and per CPU, run by run)
and ``late_commands_vs_steal`` (the late commands of the runs above and at or below the median
steal): a late command the host caused comes with steal.

``--rt-compare`` (launch harness) runs the chosen sets/seeds twice, at the launch's default
``rt_priority`` 30 and at ``rt_priority:=0`` (no SCHED_FIFO), and writes only
results/bench-peg-rt.json: per priority the success rate, braking replies, late commands, missed-cycle
and makespan figures, and their differences; results/bench-peg.json keeps the default run only.

Usage: .venv/bin/python bench/peg.py [--harness offline|launch] [--seeds 10] [--sets loose,d9,h6] [--rt-compare]
       .venv/bin/python bench/peg.py --noise SIGMA[,SIGMA...] [--scans N] [--search on|off]:
       the camera-noise sweep with the MuJoCo world (bench/peg_noise.py; results/bench-peg-noise.json).
"""
import argparse
import json
import os
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "src"))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import peg_cycle  # noqa: E402  (bench/peg_cycle.py: the cycle-time figures)

from etasl_ros_control.jsonfile import write_json  # noqa: E402


def _cpu_jiffies() -> dict[str, tuple[int, int]]:
    """(steal, total) jiffies per /proc/stat line: ``cpu`` (all CPUs), ``cpu0``, ``cpu1``, ... ({} where none)."""
    out = {}
    try:
        with open("/proc/stat") as fh:
            for line in fh:
                if not line.startswith("cpu"):
                    break
                name, *vals = line.split()
                f = [int(x) for x in vals]
                out[name] = ((f[7] if len(f) > 7 else 0), sum(f[:8]))
    except (OSError, ValueError):
        return {}
    return out


def _steal_pct(before: dict, after: dict) -> dict[str, float]:
    """Steal between two :func:`_cpu_jiffies` readings, % of each line's CPU time."""
    return {k: 100.0 * (after[k][0] - before[k][0]) / (after[k][1] - before[k][1])
            for k in before if k in after and after[k][1] > before[k][1]}


def _offline_runs(sets, seeds):
    """(peg_set, seed, noise, result) per run of the offline harness."""
    from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver
    solver, limits = make_solver({"n_pegs": 5})
    for peg_set in sets:
        for seed, noise in [(s, True) for s in range(1, seeds + 1)] + [(1, False)]:
            run = OfflinePegRun(OfflineConfig(peg_set=peg_set, seed=seed, noise=noise, record=False), solver, limits)
            r = run.run()
            yield peg_set, seed, noise, dict(r, abort_reason=r.get("abort_reason", ""))


HEADLINE = ("robot_limit_violations", "limit_violations", "saturation_events", "guard_events", "late_commands",
            "braking_replies", "relaxed_solves", "failed_solves", "late_rsi_replies", "late_rsi_replies_robot_clock",
            "late_rsi_replies_host_clock", "freeze_credited_cycles", "host_late_not_explained_by_freeze")


#: the cycle-time keys of an offline result carried into its report (bench/peg_cycle.py reads them)
CYCLE_KEYS = ("lb_blended_s", "lb_blended_ratio", "lb_blended_assumptions", "lb_blended_pieces", "time_breakdown_s",
              "time_by_stage_s")


def _launch_runs(sets, seeds, hardware, rt_priority=30, keep="bench-peg-runs"):
    """(peg_set, seed, noise, report.json or None) per run of the whole smach_peg.launch (reports kept in
    results/<keep>/ at rt_priority 30)."""
    import socket
    import tempfile
    from pathlib import Path

    from etasl_ros_control.launching import free_port, isolated_ros_env, run_launch
    for peg_set in sets:
        for seed, noise in [(s, True) for s in range(1, seeds + 1)] + [(1, False)]:
            with tempfile.TemporaryDirectory(prefix="bench_peg_") as tmp:
                port = free_port()
                args = ["sim:=true", f"hardware:={hardware}", f"peg_set:={peg_set}", f"seed:={seed}",
                        f"noise:={str(noise).lower()}", "exit_on_done:=true", f"rt_priority:={rt_priority}",
                        f"report_dir:={tmp}/results", f"gripper_port:={free_port()}",
                        f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
                j0 = _cpu_jiffies()
                run_launch("smach_peg.launch", args, port, isolated_ros_env(port, f"{tmp}/ros"), timeout_s=240)
                # time the hypervisor did not run this VM's CPUs while they wanted to run, % of CPU time;
                # per CPU too: the control loop is pinned to one, a steal there is what makes it late
                steal = _steal_pct(j0, _cpu_jiffies())
                reports = sorted(Path(tmp, "results").glob("*/report.json"))
                rep = json.loads(reports[-1].read_text()) if reports else None
            if rep is not None and rt_priority == 30:
                # keep each run's report for a look at its late events and counters afterwards
                keep_dir = Path(ROOT, "results", keep)
                keep_dir.mkdir(parents=True, exist_ok=True)
                (keep_dir / f"{peg_set}-seed{seed}-noise-{'on' if noise else 'off'}.json").write_text(json.dumps(rep))
                rep["steal_pct"] = steal.get("cpu")
                rep["steal_pct_by_cpu"] = {k: v for k, v in steal.items() if k != "cpu"}
            yield peg_set, seed, noise, rep


def _offline_report(r: dict) -> dict:
    """An offline result in the report's shape (its nulls and not_applicable as they are)."""
    from etasl_ros_control.report import build_report
    return build_report(r["pegs"], r["makespan_s"], r["lower_bound_s"], r["cycle_compute_ms"], r["switch_latency_ms"],
                        outcome="succeeded" if r["succeeded"] else "aborted", reason=r.get("abort_reason", ""),
                        not_applicable=r["not_applicable"], sources=r["sources"],
                        **{k: r.get(k) for k in HEADLINE if k in r},
                        **{k: r.get(k) for k in CYCLE_KEYS if k in r})


def _max(vals):
    vals = [v for v in vals if isinstance(v, (int, float))]
    return max(vals) if vals else None


def _mean(vals):
    vals = [v for v in vals if isinstance(v, (int, float))]
    return sum(vals) / len(vals) if vals else None


def _sum(vals):
    """Sum of the measured values and how many runs had none (null never counts as 0)."""
    got = [v for v in vals if isinstance(v, int) and not isinstance(v, bool)]
    return (sum(got) if got else None), len(vals) - len(got)


def _fmt(v, spec="") -> str:
    return "null" if v is None else format(v, spec)


def main() -> None:
    from etasl_ros_control.report import validate_report
    ap = argparse.ArgumentParser()
    ap.add_argument("--harness", choices=("offline", "launch"), default="launch")
    ap.add_argument("--hardware", choices=("kuka_rsi", "integrator"), default="kuka_rsi",
                    help="launch harness: the robot behind the launch")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--sets", default="loose,d9,h6")
    ap.add_argument("--rt-compare", action="store_true",
                    help="launch harness: rt_priority 30 vs 0, written to results/bench-peg-rt.json only")
    ap.add_argument("--load", default="",
                    help="launch harness: N[,N...] busy processes beside the stack (bench/cpu_load.py), "
                         "written to results/bench-peg-load.json only")
    a = ap.parse_args()
    sets = a.sets.split(",")
    if a.rt_compare or a.load or a.harness == "launch":
        from _workspace import require_workspace
        require_workspace("bench/peg.py")
    if a.rt_compare:
        return rt_compare(sets, a.seeds, a.hardware)
    if a.load:
        try:
            loads = [int(n) for n in a.load.split(",")]
        except ValueError:
            ap.error(f"--load must be N[,N...] (e.g. 0,2,4), got {a.load!r}")
        if any(n < 0 for n in loads):
            ap.error("--load: N >= 0")
        return load_compare(sets, a.seeds, a.hardware, loads)
    if a.harness == "offline":
        print("harness: offline (in-process TaskSolver + SceneSim + sequence logic, no ROS)", flush=True)
        results = ((ps, sd, nz, _offline_report(r)) for ps, sd, nz, r in _offline_runs(sets, a.seeds))
        harness = "offline"
    else:
        print(f"harness: launch (smach_peg.launch sim:=true hardware:={a.hardware}, one master per run)", flush=True)
        results = _launch_runs(sets, a.seeds, a.hardware)
        harness = f"launch ({a.hardware})"
    runs, ok, no_report, invalid = 0, 0, 0, 0
    reps, names, cycle_rows = [], [], []
    lat_off, dep_off = [], []
    sources_seen: dict[str, set] = {}
    t0 = time.perf_counter()
    for peg_set, seed, noise, rep in results:
        runs += 1
        name = f"{peg_set:5s} seed {seed:2d} noise {'on ' if noise else 'off'}"
        if rep is None:
            no_report += 1
            print(f"{name}: FAIL no report (counted as a failed run)", flush=True)
            continue
        reps.append(rep)
        cycle_rows.append((peg_set, rep))
        names.append(" ".join(name.split()))
        pegs = rep.get("pegs", [])
        problems = validate_report(rep)
        invalid += bool(problems)
        good = rep.get("outcome") == "succeeded" and len(pegs) == 5 and all(p.get("inserted") is True for p in pegs) \
            and not problems
        ok += int(good)
        lats = [p.get("lateral_error_mm") for p in pegs]
        deps = [p.get("depth_error_mm") for p in pegs]
        if not noise:
            lat_off += lats
            dep_off += deps
        for k, v in (rep.get("sources") or {}).items():
            sources_seen.setdefault(k, set()).add(v)
        print(f"{name}: {'ok ' if good else 'FAIL'} inserted {sum(p.get('inserted') is True for p in pegs)}/5 "
              f"makespan {_fmt(rep.get('makespan_s'), '.2f')} s lb {_fmt(rep.get('lower_bound_s'), '.2f')} s "
              f"ratio {_fmt(rep.get('lb_ratio'), '.3f')} blended lb {_fmt(rep.get('lb_blended_s'), '.2f')} s "
              f"ratio {_fmt(rep.get('lb_blended_ratio'), '.3f')} retries {sum(p.get('retries') or 0 for p in pegs)} "
              f"lateral max {_fmt(_max(lats), '.4f')} mm depth max {_fmt(_max(deps), '.4f')} mm "
              + (f"steal {_fmt(rep.get('steal_pct'), '.3f')} % (per CPU "
                 f"{' '.join(f'{v:.3f}' for v in rep.get('steal_pct_by_cpu', {}).values())}) "
                 if "steal_pct" in rep else "")
              + rep.get("reason", ""), flush=True)
        src = rep.get("sources") or {}
        na = rep.get("not_applicable") or {}
        print("    " + ", ".join(f"{k} {_fmt(rep.get(k))}" + (f" [{src[k]}]" if k in src else
                                                            " [n/a]" if k in na else " [UNMEASURED]")
                                 for k in HEADLINE), flush=True)
        for p in problems:
            print(f"    INVALID: {p}", flush=True)
    out = {"harness": harness, "runs": runs, "success_rate": ok / runs if runs else None,
           "runs_without_report": no_report, "invalid_reports": invalid,
           "makespan_max_s": _max([r.get("makespan_s") for r in reps]),
           "lb_ratio_max": _max([r.get("lb_ratio") for r in reps]),
           "lateral_error_max_mm": _max(lat_off), "depth_error_max_mm": _max(dep_off),
           "wall_s": time.perf_counter() - t0}
    for k in HEADLINE:
        total, missing = _sum([r.get(k) for r in reps])
        out[k] = total
        out[f"{k}_runs_without"] = missing      # runs where it was null (not applicable or unmeasured)
    out["sources"] = {k: sorted(v) for k, v in sources_seen.items()}
    steals = [r.get("steal_pct") for r in reps if isinstance(r.get("steal_pct"), (int, float))]
    # VM steal per run [%]: timing figures (makespan, late replies) degrade with it
    out["steal_pct_max"] = max(steals) if steals else None
    out["steal_pct_mean"] = sum(steals) / len(steals) if steals else None
    # late commands against steal, run by run: is a late command the host's or the stack's?
    out["per_run"] = [{"run": n, "late_commands": r.get("late_commands"), "steal_pct": r.get("steal_pct"),
                       "steal_pct_by_cpu": r.get("steal_pct_by_cpu"), "limit_violations": r.get("limit_violations"),
                       "limit_violations_log": r.get("limit_violations_log"),
                       "late_event_times_s": [round(e[0], 3) for e in r.get("rsi_late_events") or []]}
                      for n, r in zip(names, reps) if "steal_pct" in r]
    if steals:
        cut = sorted(steals)[len(steals) // 2]
        hi = [r for r in reps if isinstance(r.get("steal_pct"), (int, float)) and r["steal_pct"] > cut]
        lo = [r for r in reps if isinstance(r.get("steal_pct"), (int, float)) and r["steal_pct"] <= cut]
        out["late_commands_vs_steal"] = {
            "median_steal_pct": cut,
            "above_median": {"runs": len(hi), "late_commands": _sum([r.get("late_commands") for r in hi])[0]},
            "at_or_below_median": {"runs": len(lo), "late_commands": _sum([r.get("late_commands") for r in lo])[0]}}
    os.makedirs(os.path.join(ROOT, "results"), exist_ok=True)
    out.update(peg_cycle.report(cycle_rows, os.path.join(ROOT, "results", "bench-peg-cycle.png")))
    write_json(os.path.join(ROOT, "results", "bench-peg.json"), out)
    print(json.dumps(out))


RT_FIGURES = ("braking_replies", "late_commands", "late_rsi_replies", "late_rsi_replies_host_clock")


def rt_compare(sets, seeds, hardware) -> None:
    """The same launch runs at rt_priority 30 (the default) and 0; results/bench-peg-rt.json."""
    out = {"harness": f"launch ({hardware})", "sets": sets, "seeds": seeds, "by_rt_priority": {}}
    for prio in (30, 0):
        reps = []
        for peg_set, seed, noise, rep in _launch_runs(sets, seeds, hardware, rt_priority=prio):
            reps.append(rep)
            r = rep or {}
            print(f"rt_priority {prio:2d} {peg_set} seed {seed} noise {'on' if noise else 'off'}: "
                  f"{r.get('outcome', 'no report')} inserted {r.get('inserted')} makespan "
                  f"{_fmt(r.get('makespan_s'), '.2f')} s "
                  + " ".join(f"{k} {_fmt(r.get(k))}" for k in RT_FIGURES) + f" {r.get('reason', '')}", flush=True)
        out["by_rt_priority"][str(prio)] = _agg(reps)
    a, b = out["by_rt_priority"]["30"], out["by_rt_priority"]["0"]
    out["rt0_minus_rt30"] = {k: (b[k] - a[k]) if isinstance(a.get(k), (int, float)) and isinstance(b.get(k), (int, float))
                             else None for k in RT_FIGURES + ("missed_cycles", "makespan_max_s", "success_rate")}
    os.makedirs(os.path.join(ROOT, "results"), exist_ok=True)
    write_json(os.path.join(ROOT, "results", "bench-peg-rt.json"), out)
    print(json.dumps(out))


LOAD_FIGURES = ("late_commands", "braking_replies", "robot_limit_violations", "late_rsi_replies")


def _agg(reps: list) -> dict:
    """Success, makespan, the RT figures and the control process's real-time settings of runs at one setting."""
    got = [r for r in reps if r is not None]
    agg = {"runs": len(reps), "runs_without_report": len(reps) - len(got),
           "success_rate": sum(r.get("outcome") == "succeeded" and r.get("inserted") == 5 for r in got) / len(reps)
           if reps else None,
           "makespan_max_s": _max([r.get("makespan_s") for r in got]),
           "makespan_mean_s": _mean([r.get("makespan_s") for r in got]),
           # what the kernel granted, first run (the named entries; per-thread lists left out)
           "rt_policies": {k: v for k, v in ((got[0].get("rt_policies") or {}) if got else {}).items()
                           if "[" not in k}}
    for k in RT_FIGURES + LOAD_FIGURES:
        agg[k], agg[f"{k}_runs_without"] = _sum([r.get(k) for r in got])
    agg["cycles"] = _sum([((r.get("control_loop") or {}).get("cycles")) for r in got])[0]
    agg["missed_cycles"] = _sum([((r.get("control_loop") or {}).get("missed_cycles")) for r in got])[0]
    return agg


def load_compare(sets, seeds, hardware, loads) -> None:
    """The same launch runs beside N busy processes (bench/cpu_load.py) per N; results/bench-peg-load.json."""
    from cpu_load import CpuLoad, load_cpus
    out = {"harness": f"launch ({hardware})", "sets": sets, "seeds": seeds, "by_load": {}}
    for n in loads:
        reps = []
        with CpuLoad(load_cpus(n, max(os.sched_getaffinity(0)))) as load:
            policies = load.policies()
            for peg_set, seed, noise, rep in _launch_runs(sets, seeds, hardware,
                                                          keep=f"bench-peg-load-runs/load{n}"):
                reps.append(rep)
                r = rep or {}
                print(f"load {n} {peg_set} seed {seed} noise {'on' if noise else 'off'}: "
                      f"{r.get('outcome', 'no report')} inserted {r.get('inserted')} makespan {_fmt(r.get('makespan_s'), '.2f')} s "
                      + " ".join(f"{k} {_fmt(r.get(k))}" for k in RT_FIGURES + LOAD_FIGURES)
                      + f" {r.get('reason', '')}", flush=True)
        out["by_load"][str(n)] = dict(_agg(reps), load=n, load_policies=policies)
    os.makedirs(os.path.join(ROOT, "results"), exist_ok=True)
    write_json(os.path.join(ROOT, "results", "bench-peg-load.json"), out)
    for n, a in out["by_load"].items():
        loop = {k: f"{v.get('policy')} {v.get('priority')}" for k, v in a["rt_policies"].items() if isinstance(v, dict)}
        print(f"load {n}: success {_fmt(a['success_rate'], '.2f')} makespan max {_fmt(a['makespan_max_s'], '.2f')} s "
              f"late commands {_fmt(a['late_commands'])} braking {_fmt(a['braking_replies'])} robot violations "
              f"{_fmt(a['robot_limit_violations'])} rt {json.dumps(loop)}", flush=True)
    print(json.dumps(out))


if __name__ == "__main__":
    if "--noise" in sys.argv[1:]:      # the noise sweep is its own code path (bench/peg_noise.py)
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        import peg_noise
        peg_noise.main(sys.argv[1:])
    else:
        main()
