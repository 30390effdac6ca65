"""A generated task (robot mode) against the simulated peg cell, offline (no ROS).

Drives the same cell harness as the hand-written peg task's offline run
(:class:`etasl_ros_control.sequence.cell_sim.CellSim`: the KR6 model, ``q += qdot dt``
at 250 Hz through ros_control's velocity saturation, the scene simulator (grasp,
contact, camera) and a fixed gripper time); here the sequence is the generated
file's ``SEQUENCE``. Time is simulated; nothing sleeps.

Scene part names map to CAD component names by dropping the underscore
(``peg_1`` -> ``peg1``) and ``bar`` -> the assembly's reference part.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ...exceptions import CadImportError
from ...kr6 import KR6_JOINTS, KR6_LIMITS_FILE, KR6_URDF_FILE
from ...limits import JointLimitsArrays, load_joint_limits
from ...sequence.cell_sim import CellRunConfig, CellSim
from ...solver import SolverConfig, TaskSolver
from ...task import TaskContext
from ...taskfile import load_task_file
from .sequence import frame_from_flat

__all__ = ["CadSimConfig", "run_cad_task_offline"]


@dataclasses.dataclass
class CadSimConfig(CellRunConfig):
    """One offline run of a generated task (fields of :class:`CellRunConfig` plus these).

    ``task_params`` are extra globals for the task file (mode is set to "robot");
    ``n_scans`` scans are averaged per pose update (before each part's pick).

    Attributes:
        settle_s: dwell at the grasp pose before closing [s] (as the ROS sequence).
        step_timeout_s: simulated time one step may take [s].
        solver: solver parameters (default: SolverConfig()).
    """

    settle_s: float = 0.3
    step_timeout_s: float = 20.0
    solver: SolverConfig | None = None


def _cad_name(scene_name: str, base: str) -> str:
    return base if scene_name == "bar" else scene_name.replace("_", "")


def run_cad_task_offline(task_file: str, cfg: CadSimConfig | None = None) -> dict[str, Any]:
    """Run the generated task at ``task_file`` in robot mode on the simulated cell.

    Returns:
        dict with ``completed`` (every step's event arrived), ``failed_step``,
        ``makespan_s``, ``scene`` (the scene's state: per peg ``passed``,
        errors), ``inserted`` (names of passed pegs), ``part_poses`` (true final
        poses, base frame), ``block_frame`` (true bar pose), ``failed_solves``,
        ``force_cap_events``, ``max_force_n``.
    """
    cfg = cfg or CadSimConfig()
    with open(KR6_URDF_FILE) as fh:
        urdf = fh.read()
    params = dict(cfg.task_params, mode="robot")
    ctx = TaskContext(list(KR6_JOINTS), robot_description=urdf, name="etasl_controller_cmd")
    g = load_task_file(ctx, task_file, **params)     # the file runs once: its globals carry SEQUENCE
    steps, base = g["SEQUENCE"], g["BASE"]
    limits = JointLimitsArrays.from_limits(load_joint_limits(list(KR6_JOINTS), KR6_LIMITS_FILE))
    solver = TaskSolver(ctx, limits, dt=cfg.dt, config=cfg.solver or SolverConfig())
    cell = CellSim(cfg, limits)
    fmax = [0.0]

    def scan() -> None:
        for name, T in cell.scan().items():
            n = _cad_name(name, base) + "_frame"
            if n in solver.input_types:
                solver.set_input(n, T)

    def track_force(*_: Any) -> None:
        if cell.scene.attached is not None:
            fmax[0] = max(fmax[0], float(np.linalg.norm(cell.wrench[:3])))

    def step() -> list[str]:
        track_force(cell.step(solver))
        return list(solver.events)

    scan()
    solver.start(cell.q, 0.0)
    prev = None
    failed_step = None
    caps = 0
    for group, event, grip in steps:
        if group.endswith("_pick_approach"):
            scan()                                   # fresh camera poses before each part
        cmd = f"+{group}" + (f" -{prev}" if prev else "")
        ok, err = solver.activate_cmd(cmd)
        if not ok:
            raise CadImportError(f"{task_file}: SEQUENCE step '{group}': activate_cmd '{cmd}' refused: {err}")
        t_end = cell.t + cfg.step_timeout_s
        done = False
        while cell.t < t_end:
            ev = step()
            if any(e.endswith(".force_cap") for e in ev):
                caps += 1
            if event in ev:
                done = True
                break
        if not done:
            failed_step = group
            break
        if grip:
            if grip == "close":
                t_s = cell.t + cfg.settle_s
                while cell.t < t_s - 1e-9:
                    step()
            cell.gripper(solver, grip == "close", on_step=track_force)
        prev = group
    st = cell.scene.state()
    poses = {_cad_name(n, base): cell.scene.true_pose(n) for n in cell.scene.part_names()}
    return {"completed": failed_step is None, "failed_step": failed_step, "makespan_s": cell.t,
            "scene": st, "inserted": sorted(k for k, v in st["pegs"].items() if v.get("passed")),
            "part_poses": poses, "block_frame": cell.scene.true_pose("bar"), "failed_solves": cell.failed_solves,
            "saturation_events": cell.saturation_events, "limit_violations": cell.limit_violations,
            "force_cap_events": caps, "max_force_n": fmax[0],
            "outputs": {k: frame_from_flat(v) for k, v in solver.outputs.items() if len(v) == 12}}


def run_free_assembly(im, task_path: str, seed: int = 2, step_timeout: float = 20.0) -> dict[str, Any]:
    """Run a planned assembly's generated task free-floating (no robot) on the real solver: every part from a
    start pose 0.2 m back along its removal direction (plus up to 30 mm seeded offset), in the plan's order.

    ``im``: a :class:`~..analysis.pipeline.Imported`. Returns completed, makespan [s, task time], the failed step, the
    per-mate error at the end ({mate: (m, rad)}, judged by :func:`..model.geometry.check_assembly` on the parts'
    output poses) and the final poses in the base frame.
    """
    import runpy

    from ..model.geometry import check_assembly
    from .sequence import run_offline
    from ..generation.task_generation import generate_task, write_task
    asm = im.asm
    write_task(task_path, generate_task(asm, im.directions, im.report, asm.assumptions, goals=im.goals))
    ctx = TaskContext([])
    load_task_file(ctx, task_path, mode="free")
    e = np.zeros(0)
    solver = TaskSolver(ctx, JointLimitsArrays([], e, e, e, e), 0.004, SolverConfig(codegen=False))
    W = np.eye(4)
    W[:3, 3] = [0.5, 0.1, 0.05]
    solver.set_input(asm.base + "_frame", W)
    rng = np.random.default_rng(seed)
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    for p in asm.moving():
        S = W @ Tb_inv @ asm.components[p].T_asm_comp
        S[:3, 3] += -0.2 * (W[:3, :3] @ Tb_inv[:3, :3] @ im.directions[p].insertion) + rng.uniform(-0.03, 0.03, 3)
        solver.set_input(p + "_frame", S)
    solver.start(e, 0.0)
    seq = runpy.run_path(task_path, init_globals={"mode": "free"})["SEQUENCE"]
    res = run_offline(solver, seq, asm.moving(), step_timeout=step_timeout)
    poses = dict(res.trajectory[-1][2])
    poses[asm.base] = W
    to_asm = asm.components[asm.base].T_asm_comp @ np.linalg.inv(W)
    errors = check_assembly(asm, {n: to_asm @ T for n, T in poses.items()})
    return {"completed": res.completed, "makespan_s": res.time if res.completed else None,
            "failed_step": res.failed_step, "mate_errors": errors, "failed_solves": solver.stats["failed_solves"],
            "T_base_part": {n: np.linalg.inv(W) @ T for n, T in poses.items()}}
