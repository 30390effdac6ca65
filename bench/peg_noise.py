#!/usr/bin/env python3
"""Camera-noise sweep of the peg task, judged by the MuJoCo world, offline (faster than real time).

Usage: .venv/bin/python bench/peg.py --noise 0.2,0.5,1.0,2.0 [--scans 8] [--search on|off]
       [--seeds 10] [--sets loose,d9,h6] [--pegs 5]
(or this file with the same arguments).

Per camera sigma [mm] (per axis, per scan), ``--seeds`` seeds x each set run through the offline
harness (:mod:`etasl_ros_control.sequence.offline`, the task in the in-process TaskSolver, the
scene ``physics="mujoco"``), each averaging ``--scans`` scans per part pose. A run succeeds
when every peg is inserted as the engine judged it. Writes results/bench-peg-noise.json
``{"sweeps": [{sigma_mm, scans, search, runs, success_rate, makespan_s, max_force_n, retries, ...}]}``
(an entry with the same sigma, scans and search is replaced; the others stay) and
results/bench-peg-noise.png (success rate against sigma per scans/search). Never writes
bench-peg.json (the launch-path run other checks read).

``--search on|off`` switches the peg task's force-guided search (task parameter ``search``): with it
a tip that meets the surface outside the chamfer spirals on the surface under a force-limited
push until it drops in; without it the force cap ends the attempt and the sequence retries once
from the line-up with a fresh scan. Per run also: contacts, search time and path (summed over the pegs).
"""
import argparse
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src"))

OUT_JSON = os.path.join(ROOT, "results", "bench-peg-noise.json")


def parse_sigmas(text: str) -> list[float]:
    """Sigmas [mm] from '0.2,0.5,1.0'; raises SystemExit naming the fix on a bad list."""
    try:
        out = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SystemExit(f"--noise: expected sigmas in mm separated by commas, e.g. 0.2,0.5,1.0; got {text!r}")
    if not out or any(not (0.0 <= s <= 10.0) for s in out):
        raise SystemExit(f"--noise: sigmas must be 0..10 mm, got {text!r}")
    return out


def run_one(peg_set: str, seed: int, sigma_mm: float, scans: int, n_pegs: int, search: bool) -> dict:
    """One offline run with the engine; the figures the sweep aggregates."""
    from etasl_ros_control.sequence.cell_sim import PHYSICS_TASK_PARAMS
    from etasl_ros_control.sequence.offline import OfflineConfig, run_offline

    cfg = OfflineConfig(peg_set=peg_set, seed=seed, noise=sigma_mm > 0.0, n_scans=scans, n_pegs=n_pegs,
                        physics="mujoco", camera_sigma_mm=sigma_mm, record=False,
                        task_params={**PHYSICS_TASK_PARAMS, "search": bool(search)})
    res, run = run_offline(cfg)
    pegs = res["pegs"]
    return {"peg_set": peg_set, "seed": seed, "succeeded": bool(res["succeeded"]), "abort_reason": res["abort_reason"],
            "makespan_s": res["makespan_s"], "max_force_n": max((p["max_force_n"] for p in pegs), default=None),
            "retries": sum(p["retries"] for p in pegs), "inserted": sum(bool(p["inserted"]) for p in pegs),
            "jams": sum(p.get("jams", 0) for p in pegs), "collisions": sum(p.get("collisions", 0) for p in pegs),
            "contacts": sum(p.get("contacts", 0) for p in pegs),
            "search_time_s": sum(p.get("search_time_s", 0.0) for p in pegs),
            "search_path_mm": sum(p.get("search_path_mm", 0.0) for p in pegs),
            "lateral_error_max_mm": max((p["lateral_error_mm"] for p in pegs if p["lateral_error_mm"] is not None),
                                        default=None),
            "depth_error_max_mm": max((p["depth_error_mm"] for p in pegs if p.get("depth_error_mm") is not None),
                                      default=None),
            "peg_states": [p.get("state") for p in pegs]}


def physics_task_params() -> dict:
    from etasl_ros_control.sequence.cell_sim import PHYSICS_TASK_PARAMS

    return dict(PHYSICS_TASK_PARAMS)


def sweep_entry(sigma_mm: float, scans: int, search: bool, runs: list[dict], wall_s: float) -> dict:
    ok = [r for r in runs if r["succeeded"]]
    forces = [r["max_force_n"] for r in runs if r["max_force_n"] is not None]
    return {"sigma_mm": sigma_mm, "scans": scans, "search": search, "runs": len(runs),
            "success_rate": len(ok) / len(runs) if runs else None,
            "makespan_s": (sum(r["makespan_s"] for r in ok) / len(ok)) if ok else None,
            "makespan_max_s": max((r["makespan_s"] for r in ok), default=None),
            "max_force_n": max(forces) if forces else None,
            "retries": sum(r["retries"] for r in runs),
            "pegs_inserted": sum(r["inserted"] for r in runs), "jams": sum(r["jams"] for r in runs),
            "collisions": sum(r["collisions"] for r in runs), "contacts": sum(r["contacts"] for r in runs),
            "search_time_s": sum(r["search_time_s"] for r in runs),
            "search_path_mm": sum(r["search_path_mm"] for r in runs), "world": "mujoco", "harness": "offline",
            "task_params": physics_task_params(), "wall_s": wall_s,
            "per_run": runs}


def merge(path: str, entries: list[dict]) -> dict:
    """results JSON with ``entries`` replacing those with the same (sigma, scans, search)."""
    old = []
    if os.path.exists(path):
        try:
            with open(path, encoding="utf-8") as f:
                old = json.load(f).get("sweeps") or []
        except (OSError, ValueError):
            old = []
    keys = {(e["sigma_mm"], e["scans"], e["search"]) for e in entries}
    kept = [e for e in old if (e.get("sigma_mm"), e.get("scans"), e.get("search")) not in keys]
    sweeps = sorted(kept + entries, key=lambda e: (e["search"], e["scans"], e["sigma_mm"]))
    from etasl_ros_control.devices.mujoco_world import engine_version

    return {"world": "mujoco", "engine_version": engine_version(), "sweeps": sweeps}


def plot(res: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    groups: dict = {}
    for e in res["sweeps"]:
        groups.setdefault((e["scans"], e["search"]), []).append(e)
    for (scans, search), es in sorted(groups.items()):
        es = sorted(es, key=lambda e: e["sigma_mm"])
        ax.plot([e["sigma_mm"] for e in es], [100 * (e["success_rate"] or 0) for e in es], "o-",
                label=f"{scans} scan{'s' if scans > 1 else ''}, search {'on' if search else 'off'}")
    ax.set_xlabel("camera sigma per axis and scan [mm]")
    ax.set_ylabel("runs with every peg inserted [%]")
    ax.set_title("peg task under camera noise (MuJoCo, offline)")
    ax.set_ylim(-5, 105)
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noise", required=True, help="camera sigmas [mm], e.g. 0.2,0.5,1.0,2.0")
    ap.add_argument("--scans", type=int, default=8, help="scans averaged per part pose")
    ap.add_argument("--search", choices=("on", "off"), default="on")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--sets", default="loose,d9,h6")
    ap.add_argument("--pegs", type=int, default=5, help="pegs per run")
    ap.add_argument("--out", default=OUT_JSON)
    a = ap.parse_args(argv)
    sigmas = parse_sigmas(a.noise)
    if a.scans < 1:
        raise SystemExit("--scans must be >= 1")
    entries = []
    for sigma in sigmas:
        t0 = time.perf_counter()
        runs = []
        for peg_set in a.sets.split(","):
            for seed in range(1, a.seeds + 1):
                r = run_one(peg_set, seed, sigma, a.scans, a.pegs, a.search == "on")
                runs.append(r)
                print(f"sigma {sigma} mm {peg_set} seed {seed}: {'ok' if r['succeeded'] else 'FAILED ' + r['abort_reason']}"
                      f" inserted {r['inserted']}/{a.pegs} makespan {r['makespan_s']:.2f} s max force "
                      f"{r['max_force_n']:.1f} N retries {r['retries']}", flush=True)
        e = sweep_entry(sigma, a.scans, a.search == "on", runs, time.perf_counter() - t0)
        entries.append(e)
        print(f"sigma {sigma} mm, {a.scans} scans, search {a.search}: success {e['success_rate']:.2f} of {e['runs']}, "
              f"makespan {e['makespan_s']} s, max force {e['max_force_n']} N, retries {e['retries']}", flush=True)
    res = merge(a.out, entries)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(res, f, indent=1)
    plot(res, os.path.splitext(a.out)[0] + ".png")
    print(json.dumps([{k: v for k, v in e.items() if k != "per_run"} for e in entries]))


if __name__ == "__main__":
    main()
