#!/usr/bin/env python3
"""STEP import figures: per multi-part assembly of config/cad (parts, DOF report, sequence, the generated task's
makespan and its success in simulation on the KR6 and the UR5e), the peg bar's STEP task against the hand-written
task (offline makespan, one run of each, simulated time), and the wall time of cad_to_task per shipped STEP file.

Usage: .venv/bin/python bench/cad_step.py [--seed 1] [--no-noise] [--assemblies-only] [--no-sim]
           [--only lug_hinge,pins_lid] [--robots kr6,ur5e] [--camera-base-offset DX,DY,DZ] [--out FILE]
Prints a table and, last, the JSON object it writes (default results/bench-cad-step.json, through
jsonfile.write_json): makespans [s], per-file conversion wall time [s], per assembly figures, the load average
and the steal share of the run (timings vary with the host).

Per assembly: ``makespan_free_s`` is the generated task run free-floating on the real solver (task time, no
robot: cad.runs.sim_run.run_free_assembly), ``placed_free`` every mate within 1e-4 m / 1e-3 rad at the end by the
geometric check. ``sim`` (per robot) is the real path (``sim_runner``): cad.runs.sim_launch.run_assembly_sim runs
``cad_assembly.launch robot:=<robot> mates:=<file>`` on a private ROS master (scene:=robot: the integrator,
real-time paced; the task generated at launch; the cad sequence; the Robotiq simulator and driver; the parts
in cad_robot_scene), then cad.runs.placement.judge_placement judges the scene's final part poses against the
file's CAD poses (relative to the base part as it stands) within the generated task's tolerances.
``success_sim``: true when the sequence succeeded and every part asked was placed so; false with its reason;
null with its reason when nothing could be judged or the run was not made (--no-sim). ``makespan_sim_s``:
the sequence's ROS time, start to end (null unless it succeeded). An assembly's ``success_sim`` is true
when every robot's run is, false when one is false, else null. ``--camera-base-offset`` gives the camera a
calibration error on the base part (the task's goal is then wrong by it: a check that the judge can fail).
"""
import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src"))

from etasl_ros_control.cad.runs.sim_run import CadSimConfig, run_cad_task_offline  # noqa: E402
from etasl_ros_control.jsonfile import json_safe, write_json  # noqa: E402
from etasl_ros_control.nodes.cad_to_task import run as cad_to_task  # noqa: E402
from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver  # noqa: E402
from etasl_ros_control.solver import SolverConfig  # noqa: E402


def _steal() -> tuple[int, int]:
    with open("/proc/stat") as fh:
        f = [int(x) for x in fh.readline().split()[1:]]
    return f[7] if len(f) > 7 else 0, sum(f)


MULTI_PART = ("lug_hinge", "shaft_rings", "pins_lid", "bracket_cover")
ROBOTS = ("kr6", "ur5e")


def _combined(sim: dict) -> tuple:
    """An assembly's success_sim over its robots' runs and the reason when not true."""
    vals = [r["success_sim"] for r in sim.values()]
    if vals and all(v is True for v in vals):
        return True, None
    why = "; ".join(f"{robot}: {r['reason']}" for robot, r in sim.items() if r["success_sim"] is not True)
    return (False if any(v is False for v in vals) else None), why or "not run"


def sim_figures(name: str, im, robots, tmp: Path, offset) -> dict:
    """Per robot: the assembly's generated task through cad_assembly.launch, judged by the placement judge."""
    from etasl_ros_control.cad.runs.sim_launch import run_assembly_sim
    out = {}
    for robot in robots:
        out[robot] = run_assembly_sim(im, str(REPO / "config" / "cad" / f"{name}.step"), robot,
                                      tmp / f"{name}_{robot}", camera_base_offset_m=offset)
        r = out[robot]
        print(f"  sim {robot}: success {r['success_sim']}, placed {r['parts_placed']}/{r['parts_asked']}, "
              f"makespan {r['makespan_sim_s']} s, wall {r['wall_s']} s" + (f"; {r['reason']}" if r["reason"] else ""),
              flush=True)
    return out


def assembly_figures(tmp: Path, seed: int, names, robots, offset) -> dict:
    """Parts, DOF report, sequence, makespan and success of each multi-part assembly's generated task."""
    from etasl_ros_control.cad.analysis.pipeline import import_assembly
    from etasl_ros_control.cad.generation.plan_report import plan_report
    from etasl_ros_control.cad.runs.sim_launch import SIM_RUNNER
    from etasl_ros_control.cad.runs.sim_run import run_free_assembly
    out = {}
    for name in names:
        im = import_assembly(str(REPO / "config" / "cad" / f"{name}.step"))
        rep = plan_report(im)
        run = run_free_assembly(im, str(tmp / f"{name}_free.py"), seed=seed)
        worst = max(((lin, ang) for lin, ang in run["mate_errors"].values()), default=(0.0, 0.0),
                    key=lambda x: x[0] + 0.1 * x[1])
        f = out[name] = {
            "parts": rep["parts"], "sequence": rep["sequence"], "precedence": rep["precedence"],
            "dof": {f"{p['a']}/{p['b']}": [p["dof_removed"], p["dof_left"]] for p in rep["pairs"]},
            "goals": rep["goals"], "makespan_free_s": run["makespan_s"],
            "placed_free": run["completed"] and all(lin < 1e-4 and ang < 1e-3
                                                    for lin, ang in run["mate_errors"].values()),
            "worst_mate_error_m_rad": [float(worst[0]), float(worst[1])]}
        print(f"{name}: parts {len(f['parts'])}, sequence {' -> '.join(f['sequence'])}, DOF (removed, left) "
              f"{f['dof']}\n  free DOFs driven: {f['goals']}; makespan (free) {f['makespan_free_s']} s, placed "
              f"{f['placed_free']}, worst mate error {f['worst_mate_error_m_rad']}", flush=True)
        f["sim_runner"] = SIM_RUNNER if robots else None
        f["sim"] = sim_figures(name, im, robots, tmp, offset) if robots else {}
        f["success_sim"], f["success_sim_reason"] = _combined(f["sim"]) if robots else \
            (None, "not run (--no-sim)")
    return out


def peg_bar_figures(tmp: Path, seed: int, noise: bool) -> dict:
    """cad_to_task wall time per shipped STEP file; the peg bar's STEP task against the hand-written one."""
    convert = {}
    for f in sorted((REPO / "config" / "cad").glob("*.step")):
        t = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cad_to_task([str(f), "-o", str(tmp / f"{f.stem}_task.py")])
        convert[f.name] = round(time.perf_counter() - t, 3) if rc == 0 else None
    vm = SolverConfig(codegen=False)
    res = run_cad_task_offline(str(tmp / "pegbar_task.py"),
                               CadSimConfig(peg_set="h6", seed=seed, noise=noise, solver=vm))
    solver, limits = make_solver(None, 0.004, vm)
    # the hand-written task on the generated SEQUENCE's at-rest grasp and release: tasks compared like with like
    ref = OfflinePegRun(OfflineConfig(peg_set="h6", seed=seed, noise=noise, overlap=False),
                        solver, limits).run()
    ratio = res["makespan_s"] / ref["makespan_s"] if ref["succeeded"] and res["completed"] else None
    print(f"{'file':<22} cad_to_task wall [s]")
    for k, v in convert.items():
        print(f"{k:<22} {v if v is not None else 'failed'}")
    print(f"pegbar.step task: {res['makespan_s']:.2f} s, {len(res['inserted'])}/5 inserted; hand-written: "
          f"{ref['makespan_s']:.2f} s; ratio {ratio if ratio is None else round(ratio, 4)}")
    return {"step_makespan_s": res["makespan_s"], "step_inserted": len(res["inserted"]),
            "hand_written_makespan_s": ref["makespan_s"] if ref["succeeded"] else None,
            "ratio": ratio, "convert_wall_s": convert}


def _csv(text: str) -> list:
    return [v.strip() for v in text.split(",") if v.strip()]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-noise", action="store_true")
    ap.add_argument("--assemblies-only", action="store_true", help="skip the peg bar runs and the conversions")
    ap.add_argument("--no-sim", action="store_true", help="skip the cad_assembly.launch runs (success_sim null)")
    ap.add_argument("--only", default=",".join(MULTI_PART), help="assemblies, comma-separated")
    ap.add_argument("--robots", default=",".join(ROBOTS), help="robot presets for the sim runs, comma-separated")
    ap.add_argument("--camera-base-offset", help="DX,DY,DZ [m]: camera calibration error on the base part")
    ap.add_argument("--out", default=str(REPO / "results" / "bench-cad-step.json"))
    a = ap.parse_args()
    names, robots = _csv(a.only), ([] if a.no_sim else _csv(a.robots))
    bad = [n for n in names if n not in MULTI_PART] + [r for r in robots if r not in ROBOTS]
    if bad:
        ap.error(f"unknown {bad}: assemblies are {', '.join(MULTI_PART)}; robots {', '.join(ROBOTS)}")
    try:
        offset = [float(v) for v in _csv(a.camera_base_offset)] if a.camera_base_offset else None
    except ValueError:
        offset = []
    if offset is not None and len(offset) != 3:
        ap.error(f"--camera-base-offset wants DX,DY,DZ in m (e.g. 0.002,0,0), got {a.camera_base_offset!r}")
    s0 = _steal()
    tmp = Path(tempfile.mkdtemp(prefix="bench-cad-step-"))
    out = {"assemblies": assembly_figures(tmp, a.seed, names, robots, offset), "camera_base_offset_m": offset}
    if not a.assemblies_only:
        out.update(peg_bar_figures(tmp, a.seed, not a.no_noise))
    s1 = _steal()
    out.update(loadavg=os.getloadavg()[0], steal_share=round((s1[0] - s0[0]) / max(1, s1[1] - s0[1]), 4))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    write_json(a.out, out)
    for n, f in out["assemblies"].items():
        print(f"{n}: success_sim {f['success_sim']}" + (f" ({f['success_sim_reason']})" if f["success_sim_reason"]
                                                        else ""))
    print(f"written: {a.out}")
    print(json.dumps(json_safe(out)))


if __name__ == "__main__":
    main()
