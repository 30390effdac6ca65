"""``cad_to_task preview``: the free-floating run of a generated task, parts drawn in rviz (the ROS adapter of
:mod:`..cad.runs.preview`; parameters and topics are documented there)."""
from __future__ import annotations

import os
import runpy
import tempfile

import numpy as np

__all__ = ["main"]


def _free_solver(rospy, im):
    """The generated task in free mode on a started solver, the parts at their seeded start poses."""
    from ..cad.generation.meshing import write_part_meshes
    from ..cad.runs.preview import start_poses
    from ..cad.generation.task_generation import generate_task, write_task
    from ..limits import JointLimitsArrays
    from ..solver import SolverConfig, TaskSolver
    from ..task import TaskContext
    from ..taskfile import load_task_file
    asm = im.asm
    mesh_dir = rospy.get_param("~mesh_dir", "") or tempfile.mkdtemp(prefix="cad_meshes_")
    meshes = write_part_meshes(asm, mesh_dir)
    task = rospy.get_param("~task_file", "") or os.path.join(tempfile.mkdtemp(), f"{asm.name}_task.py")
    write_task(task, generate_task(asm, im.directions, im.report, asm.assumptions + im.notes, goals=im.goals))
    ctx = TaskContext([])
    load_task_file(ctx, task, mode="free")
    e = np.zeros(0)
    solver = TaskSolver(ctx, JointLimitsArrays([], e, e, e, e), 0.004, SolverConfig(codegen=False))
    W = np.eye(4)
    W[:3, 3] = rospy.get_param("~origin", [0.5, 0.0, 0.1])
    solver.set_input(asm.base + "_frame", W)
    for p, S in start_poses(asm, im.directions, W, int(rospy.get_param("~seed", 1))).items():
        solver.set_input(p + "_frame", S)
    solver.start(e, 0.0)
    steps = runpy.run_path(task, init_globals={"mode": "free"})["SEQUENCE"]
    return solver, steps, W, meshes


def _play(rospy, asm, solver, steps, W, meshes, pub) -> tuple[bool, float, dict]:
    """Run the steps in ROS time (``~speed``), markers at ``~rate_hz``; (completed, task time [s], final poses)."""
    from ..cad.runs.preview import _markers
    from ..cad.runs.sequence import frame_from_flat
    frame_id = rospy.get_param("~frame_id", "base_link")
    speed = float(rospy.get_param("~speed", 1.0))
    every = max(1, int(round(1.0 / (0.004 * float(rospy.get_param("~rate_hz", 25.0))))))
    e = np.zeros(0)

    def poses() -> dict:
        out = {p: frame_from_flat(solver.output(p + "_pose")) for p in asm.moving()}
        out[asm.base] = W
        return out
    t, prev, cycle, completed = 0.0, None, 0, True
    t_ros0 = rospy.get_time()
    for group, event, _g in steps:
        solver.activate_cmd(f"+{group}" + (f" -{prev}" if prev else ""))
        t_end = t + 20.0
        done = False
        while t < t_end and not rospy.is_shutdown():
            t += 0.004
            solver.update(e, t)
            cycle += 1
            if cycle % every == 0:
                pub.publish(_markers(asm, poses(), frame_id, rospy.Time.now(), meshes))
                while not rospy.is_shutdown() and rospy.get_time() - t_ros0 < t / speed:
                    rospy.sleep(0.002)
            if event in solver.events:
                done = True
                break
        if not done:
            completed = False
            break
        prev = group
    final = poses()
    pub.publish(_markers(asm, final, frame_id, rospy.Time.now(), meshes))
    return completed, t, final


def main() -> None:
    import json

    import rospy
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    from ..cad.model.geometry import check_assembly
    from ..cad.analysis.pipeline import import_assembly
    from ..jsonfile import write_json
    rospy.init_node("cad_preview")
    im = import_assembly(rospy.get_param("~mates"))       # the planned order, base and directions
    asm = im.asm
    solver, steps, W, meshes = _free_solver(rospy, im)
    pub = rospy.Publisher("~markers", MarkerArray, queue_size=2, latch=True)
    res_pub = rospy.Publisher("~result", String, queue_size=1, latch=True)
    completed, t, final = _play(rospy, asm, solver, steps, W, meshes, pub)
    errs = check_assembly(asm, final)
    ok = completed and all(lin < 1e-4 and ang < 1e-3 for lin, ang in errs.values())
    res = {"assembly": asm.name, "completed": completed, "makespan_s": t, "ok": ok,
           "sequence": list(im.plan.sequence),
           "mates": {k: {"linear_m": lin, "angular_rad": ang} for k, (lin, ang) in errs.items()}}
    res_pub.publish(String(json.dumps(res)))
    path = rospy.get_param("~result_file", "")
    if path:
        write_json(path, res)
    (rospy.loginfo if ok else rospy.logerr)("cad_preview: %s %s in %.2f s", asm.name,
                                            "all mates hold" if ok else "NOT assembled", t)
    if rospy.get_param("~exit_on_done", False):
        rospy.sleep(0.5)
        return
    rospy.spin()
