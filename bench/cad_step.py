#!/usr/bin/env python3
"""STEP import figures: per multi-part assembly of config/cad (parts, DOF report, sequence, the generated task's
makespan and success), the peg bar's STEP task against the hand-written task (offline makespan, one run of
each, simulated time), and the wall time of cad_to_task per shipped STEP file (read, infer, plan, sweep, generate).

Usage: .venv/bin/python bench/cad_step.py [--seed 1] [--no-noise] [--assemblies-only]
Prints a table and one JSON line (makespans [s, simulated], ratio, per-file conversion wall time [s], per
assembly figures, the load average and the steal share of the run: timings vary with the host).

Per assembly: ``makespan_free_s`` is the generated task run free-floating on the real solver (task time, no
robot: cad.sim_run.run_free_assembly), ``success_free`` every mate within 1e-4 m / 1e-3 rad at the end by the
geometric check; ``success_sim`` (robot on the simulated cell through cad_assembly.launch) is null with its
reason: this bench does not start ROS.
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

from etasl_ros_control.cad.sim_run import CadSimConfig, run_cad_task_offline  # noqa: E402
from etasl_ros_control.nodes.cad_to_task import run as cad_to_task  # noqa: E402
from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver  # noqa: E402
from etasl_ros_control.solver import SolverConfig  # noqa: E402


def _steal() -> tuple[int, int]:
    with open("/proc/stat") as fh:
        f = [int(x) for x in fh.readline().split()[1:]]
    return f[7] if len(f) > 7 else 0, sum(f)


MULTI_PART = ("lug_hinge", "shaft_rings", "pins_lid", "bracket_cover")


def assembly_figures(tmp: Path, seed: int) -> dict:
    """Parts, DOF report, sequence, makespan and success of each multi-part assembly's generated task."""
    from etasl_ros_control.cad.pipeline import import_assembly
    from etasl_ros_control.cad.plan_report import plan_report
    from etasl_ros_control.cad.sim_run import run_free_assembly
    out = {}
    for name in MULTI_PART:
        im = import_assembly(str(REPO / "config" / "cad" / f"{name}.step"))
        rep = plan_report(im)
        run = run_free_assembly(im, str(tmp / f"{name}_free.py"), seed=seed)
        worst = max(((lin, ang) for lin, ang in run["mate_errors"].values()), default=(0.0, 0.0),
                    key=lambda x: x[0] + 0.1 * x[1])
        out[name] = {"parts": rep["parts"], "sequence": rep["sequence"], "precedence": rep["precedence"],
                     "dof": {f"{p['a']}/{p['b']}": [p["dof_removed"], p["dof_left"]] for p in rep["pairs"]},
                     "goals": rep["goals"], "makespan_free_s": run["makespan_s"],
                     "placed_free": run["completed"] and all(lin < 1e-4 and ang < 1e-3
                                                             for lin, ang in run["mate_errors"].values()),
                     "worst_mate_error_m_rad": [float(worst[0]), float(worst[1])],
                     "success_sim": None, "success_sim_reason": "not run: this bench does not start ROS"}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-noise", action="store_true")
    ap.add_argument("--assemblies-only", action="store_true", help="skip the peg bar runs and the conversions")
    a = ap.parse_args()
    s0 = _steal()
    tmp = Path(tempfile.mkdtemp())
    asm = assembly_figures(tmp, a.seed)
    for n, f in asm.items():
        print(f"{n}: parts {len(f['parts'])}, sequence {' -> '.join(f['sequence'])}, DOF (removed, left) {f['dof']}")
        print(f"  free DOFs driven: {f['goals']}; makespan (free) {f['makespan_free_s']} s, placed {f['placed_free']}"
              f", worst mate error {f['worst_mate_error_m_rad']}; sim: {f['success_sim_reason']}")
    if a.assemblies_only:
        print(json.dumps({"assemblies": asm, "loadavg": os.getloadavg()[0]}))
        return
    convert = {}
    for f in sorted((REPO / "config" / "cad").glob("*.step")):
        t = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = cad_to_task([str(f), "-o", str(tmp / f"{f.stem}_task.py")])
        convert[f.name] = round(time.perf_counter() - t, 3) if rc == 0 else None
    vm = SolverConfig(codegen=False)
    res = run_cad_task_offline(str(tmp / "pegbar_task.py"),
                               CadSimConfig(peg_set="h6", seed=a.seed, noise=not a.no_noise, solver=vm))
    solver, limits = make_solver(None, 0.004, vm)
    # the hand-written task on the generated SEQUENCE's at-rest grasp and release: tasks compared like with like
    ref = OfflinePegRun(OfflineConfig(peg_set="h6", seed=a.seed, noise=not a.no_noise, overlap=False),
                        solver, limits).run()
    s1 = _steal()
    ratio = res["makespan_s"] / ref["makespan_s"] if ref["succeeded"] and res["completed"] else None
    print(f"{'file':<22} cad_to_task wall [s]")
    for k, v in convert.items():
        print(f"{k:<22} {v if v is not None else 'failed'}")
    print(f"pegbar.step task: {res['makespan_s']:.2f} s, {len(res['inserted'])}/5 inserted; hand-written: "
          f"{ref['makespan_s']:.2f} s; ratio {ratio if ratio is None else round(ratio, 4)}")
    steal = (s1[0] - s0[0]) / max(1, s1[1] - s0[1])
    print(json.dumps({"step_makespan_s": res["makespan_s"], "step_inserted": len(res["inserted"]),
                      "hand_written_makespan_s": ref["makespan_s"] if ref["succeeded"] else None,
                      "ratio": ratio, "convert_wall_s": convert, "assemblies": asm, "loadavg": os.getloadavg()[0],
                      "steal_share": round(steal, 4)}))


if __name__ == "__main__":
    main()
