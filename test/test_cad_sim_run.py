"""The peg bar's generated task (robot mode) against the simulated cell, offline: inserted, fast, exact."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.cad.model.geometry import check_assembly
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.runs.sim_run import CadSimConfig, run_cad_task_offline
from etasl_ros_control.nodes.cad_to_task import run as cli
from etasl_ros_control.solver import SolverConfig

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"
VM = SolverConfig(codegen=False)      # no C compile in tests


@pytest.fixture(scope="module")
def pegbar_task(tmp_path_factory):
    out = tmp_path_factory.mktemp("cad") / "pegbar_task.py"
    assert cli([str(CAD / "pegbar_calc.txt"), "-o", str(out)]) == 0
    return out


@pytest.mark.slow
def test_pegbar_all_h6_pegs_inserted_within_5_percent_of_the_hand_written_task(pegbar_task):
    from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver
    res = run_cad_task_offline(str(pegbar_task), CadSimConfig(peg_set="h6", seed=1, noise=True, solver=VM))
    assert res["completed"], res["failed_step"]
    assert res["inserted"] == [f"peg_{i}" for i in range(1, 6)]
    assert all(p["state"] == "inserted" and p["passed"] for p in res["scene"]["pegs"].values())
    assert res["failed_solves"] == 0 and res["force_cap_events"] == 0
    assert res["max_force_n"] < 40.0
    solver, limits = make_solver(None, 0.004, VM)
    # the hand-written task on the same at-rest grasp and release as the generated SEQUENCE (no overlap)
    ref = OfflinePegRun(OfflineConfig(peg_set="h6", seed=1, noise=True, overlap=False), solver, limits).run()
    assert ref["succeeded"]
    assert abs(res["makespan_s"] / ref["makespan_s"] - 1.0) <= 0.05, (res["makespan_s"], ref["makespan_s"])


@pytest.mark.slow
def test_pegbar_mates_hold_in_the_scene_kinematic_check(pegbar_task):
    res = run_cad_task_offline(str(pegbar_task), CadSimConfig(peg_set="h6", seed=2, noise=False, solver=VM))
    assert res["completed"] and len(res["inserted"]) == 5
    asm = read_mates(CAD / "pegbar_calc.txt")
    poses = {k: v for k, v in res["part_poses"].items() if k in asm.components}   # true poses from the scene
    assert np.allclose(poses["block"], res["block_frame"])
    for k, (lin, ang) in check_assembly(asm, poses).items():
        assert lin < 1e-4 and ang < 1e-3, (k, lin, ang)
