"""A CAD assembly's generated task run in simulation through ``cad_assembly.launch`` on a robot, then judged.

The real path of ``bench/cad_step.py``: ``roslaunch etasl_ros_control cad_assembly.launch robot:=<robot>
mates:=<file> exit_on_done:=true`` (scene:=robot: the control node with the integrator, real-time paced; the
eTaSL controller running the task cad_to_task writes at launch; the cad sequence (SMACH); the Robotiq
simulator and driver; the parts in ``cad_robot_scene``) on a private ROS master at a free port, free device
ports. The sequence writes its result (with the scene's final state) to a file; the run is then judged by
:func:`.placement.judge_placement` (the scene's part poses against the file's CAD poses, the generated task's
tolerances), not by the sequence or the task.

Units: m, rad, s.
"""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, Optional, Sequence

from ...launching import free_port, isolated_ros_env, run_launch
from .placement import judge_placement, task_tolerances

__all__ = ["SIM_RUNNER", "run_assembly_sim"]

#: what ran, as the bench's JSON names it
SIM_RUNNER = "cad_assembly.launch scene:=robot (hardware:=integrator, real-time paced), private roscore"


def _not_judged(reason: str, wall_s: float, rc: Optional[int]) -> dict[str, Any]:
    return {"success_sim": None, "reason": reason, "outcome": None, "makespan_sim_s": None, "parts_asked": None,
            "parts_released": None, "parts_placed": None, "parts": {}, "scene_mates_ok": None,
            "wall_s": round(wall_s, 1), "launch_rc": rc}


def run_assembly_sim(im, mates_file: str, robot: str, work: Path, timeout_s: float = 420.0,
                     camera_base_offset_m: Optional[Sequence[float]] = None) -> dict[str, Any]:
    """Run ``mates_file``'s generated task on ``robot`` (kr6 | ur5e) in simulation and judge it.

    Args:
        im: the file imported (:func:`..analysis.pipeline.import_assembly`): its CAD poses are the judge's goal.
        mates_file: the STEP / mate file handed to the launch.
        work: a fresh folder for the task file, the result and the ROS logs.
        timeout_s: wall time after which the launch is stopped [s].
        camera_base_offset_m: a calibration error of the camera on the base part [m] (tests: a wrong goal).

    Returns:
        ``success_sim`` (True / False / None: nothing to judge), ``reason`` (None on success), ``outcome`` and
        ``makespan_sim_s`` of the sequence, ``parts_asked`` / ``parts_released`` / ``parts_placed`` and per part
        errors (see :func:`.placement.judge_placement`), ``scene_mates_ok`` (the scene's own mate check),
        ``steps`` done, ``wall_s``, ``launch_rc``.
    """
    work.mkdir(parents=True, exist_ok=True)
    result, task = work / "result.json", work / "task.py"
    args = [f"robot:={robot}", f"mates:={mates_file}", f"task_file:={task}", "exit_on_done:=true",
            f"result_file:={result}", f"gripper_port:={free_port()}"]
    if camera_base_offset_m is not None:
        args.append("camera_base_offset:=[" + ", ".join(repr(float(v)) for v in camera_base_offset_m) + "]")
    port = free_port()
    t0 = time.monotonic()
    rc = run_launch("cad_assembly.launch", args, port, isolated_ros_env(port, str(work / "ros")), timeout_s)
    wall = time.monotonic() - t0
    if not result.exists():
        why = "stopped at the timeout" if rc is None else f"exit code {rc}"
        return _not_judged(f"the launch ended ({why}, {wall:.0f} s wall) without a sequence result: not judged "
                           f"(ROS logs in {work / 'ros'})", wall, rc)
    res = json.loads(result.read_text())
    scene = res.get("scene") or {}
    if "parts" not in scene:
        return _not_judged(f"the sequence's result holds no scene state ({scene.get('error', 'none')}): "
                           f"not judged; sequence {res.get('outcome')}: {res.get('reason')}", wall, rc)
    verdict = judge_placement(im.asm, scene, task_tolerances(str(task)))
    ok_seq = res.get("outcome") == "succeeded"
    reasons = ([] if ok_seq else [f"sequence {res.get('outcome')}: {res.get('reason')}"]) + \
        ([verdict["reason"]] if verdict["reason"] else [])
    return {"success_sim": ok_seq and verdict["success"], "reason": "; ".join(reasons) or None,
            "outcome": res.get("outcome"), "makespan_sim_s": res.get("makespan_s") if ok_seq else None,
            "parts_asked": verdict["parts_asked"], "parts_released": verdict["parts_released"],
            "parts_placed": verdict["parts_placed"], "parts": verdict["parts"], "scene_mates_ok": scene.get("ok"),
            "steps": res.get("steps"), "wall_s": round(wall, 1), "launch_rc": rc}
