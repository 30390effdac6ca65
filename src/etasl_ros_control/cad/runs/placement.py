"""The placement judge of a simulated assembly run: each part's final pose against its CAD pose.

Used by ``bench/cad_step.py`` on what the simulated world reports after a generated task ran
(``cad_robot_scene``'s ``~state``: every part's world pose, which parts were released). It
shares nothing with the code that computed the robot's command: the poses come from the scene
(forward kinematics of the joint states, the part held where the gripper caught it), the goal
from the STEP/mate file's assembled poses (relative to the reference part as it really stands),
and the tolerances from the generated task's own monitors.

Tolerance of a part (the task's error budget, from its file): position ``TOL_FINE`` (the pick
monitor: how far the tool may be from the grasp frame when the fingers close, so the part sits
in the hand by that much off the task's belief) plus the part's ``insert_tol`` (where the insert
monitor calls it done); angle ``2 * TOL_FINE / 0.1`` rad (the pick and the line-up monitors
count 0.1 m per rad; the insert monitor checks no angle).

Units: m, rad.
"""
from __future__ import annotations

import math
import runpy
from typing import Any

import numpy as np

from ...rotations import quat_to_matrix
from ..model.assembly import Assembly

__all__ = ["PartTolerance", "task_tolerances", "judge_placement"]

#: monitor weight of rotation in the generated tasks' frame errors [m/rad]
ROT_WEIGHT_M_PER_RAD = 0.1

PartTolerance = tuple[float, float]     # (position [m], angle [rad])


def task_tolerances(task_file: str) -> dict[str, PartTolerance]:
    """Per moving part of a generated task file: (position [m], angle [rad]) tolerance (module docstring).

    The file runs once in free mode (its globals only: ``PARTS``, ``TOL_FINE``; nothing is solved).
    """
    g = runpy.run_path(task_file, init_globals={"mode": "free"})
    fine = float(g["TOL_FINE"])
    return {p: (fine + float(d["insert_tol"]), 2.0 * fine / ROT_WEIGHT_M_PER_RAD) for p, d in g["PARTS"].items()}


def _world_pose(part: dict) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(part["quat_xyzw"])
    T[:3, 3] = part["position_m"]
    return T


def _angle(R: np.ndarray) -> float:
    return float(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))


def judge_placement(asm: Assembly, scene_state: dict[str, Any], tol: dict[str, PartTolerance]) -> dict[str, Any]:
    """Judge a run from the scene's final state.

    Args:
        asm: the assembly as read from its file (``T_asm_comp``: the CAD poses).
        scene_state: the scene's JSON state: ``parts`` {name: {position_m, quat_xyzw}} (world), ``placed``
            (released parts), ``attached``.
        tol: per moving part (position [m], angle [rad]), e.g. :func:`task_tolerances`.

    Returns:
        ``parts`` {part: {released, position_error_m, angle_error_rad, tol_m, tol_rad, placed}},
        ``parts_asked``, ``parts_released``, ``parts_placed`` (released and within tolerance), ``success``
        (every part asked placed) and ``reason`` (None on success: which parts are off or missing).
    """
    base = asm.base
    poses = scene_state.get("parts") or {}
    released = set(scene_state.get("placed") or [])
    asked = list(asm.moving())
    T_cad_base_inv = np.linalg.inv(asm.components[base].T_asm_comp)
    out: dict[str, dict[str, Any]] = {}
    if base not in poses:
        return {"parts": {}, "parts_asked": len(asked), "parts_released": len(released & set(asked)),
                "parts_placed": 0, "success": False, "reason": f"the scene reports no pose of the base '{base}'"}
    T_base_inv = np.linalg.inv(_world_pose(poses[base]))
    for p in asked:
        t_m, t_rad = tol[p]
        row: dict[str, Any] = {"released": p in released, "tol_m": t_m, "tol_rad": t_rad,
                               "position_error_m": None, "angle_error_rad": None, "placed": False}
        if p in poses:
            E = np.linalg.inv(T_cad_base_inv @ asm.components[p].T_asm_comp) @ (T_base_inv @ _world_pose(poses[p]))
            row["position_error_m"] = float(np.linalg.norm(E[:3, 3]))
            row["angle_error_rad"] = _angle(E[:3, :3])
            row["placed"] = row["released"] and row["position_error_m"] <= t_m and row["angle_error_rad"] <= t_rad
        out[p] = row
    off = [f"{p} ({'not released' if not r['released'] else _off(r)})" for p, r in out.items() if not r["placed"]]
    return {"parts": out, "parts_asked": len(asked), "parts_released": sum(r["released"] for r in out.values()),
            "parts_placed": sum(r["placed"] for r in out.values()), "success": not off,
            "reason": None if not off else "not placed within the task's tolerances: " + ", ".join(off)}


def _off(r: dict[str, Any]) -> str:
    if r["position_error_m"] is None:
        return "no pose in the scene"
    return (f"{r['position_error_m'] * 1e3:.3g} mm / {r['angle_error_rad'] * 1e3:.3g} mrad from its CAD pose, "
            f"tolerance {r['tol_m'] * 1e3:.3g} mm / {r['tol_rad'] * 1e3:.3g} mrad")
