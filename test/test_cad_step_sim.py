"""pegbar.step to a running task: robot mode on the simulated cell (offline), 5/5 h6 pegs within 5 % of the
hand-written task's makespan (both measured in this test); and the part meshes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cad_steps import CAD
from etasl_ros_control.cad.model.geometry import check_assembly
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.generation.meshing import read_stl, tessellate, write_part_meshes, write_stl
from etasl_ros_control.cad.runs.sim_run import CadSimConfig, run_cad_task_offline
from etasl_ros_control.nodes.cad_to_task import run as cli
from etasl_ros_control.solver import SolverConfig

VM = SolverConfig(codegen=False)


@pytest.fixture(scope="module")
def step_task(tmp_path_factory):
    out = tmp_path_factory.mktemp("step") / "pegbar_step_task.py"
    assert cli([str(CAD / "pegbar.step"), "-o", str(out)]) == 0
    return out


@pytest.mark.slow
def test_pegbar_step_inserts_all_h6_pegs_within_5_percent_of_the_hand_written_task(step_task):
    from etasl_ros_control.sequence.offline import OfflineConfig, OfflinePegRun, make_solver
    res = run_cad_task_offline(str(step_task), CadSimConfig(peg_set="h6", seed=1, noise=True, solver=VM))
    assert res["completed"], res["failed_step"]
    assert res["inserted"] == [f"peg_{i}" for i in range(1, 6)]
    assert res["failed_solves"] == 0 and res["force_cap_events"] == 0 and res["max_force_n"] < 40.0
    solver, limits = make_solver(None, 0.004, VM)
    # the hand-written task on the same at-rest grasp and release as the generated SEQUENCE (no overlap)
    ref = OfflinePegRun(OfflineConfig(peg_set="h6", seed=1, noise=True, overlap=False), solver, limits).run()
    assert ref["succeeded"]
    assert abs(res["makespan_s"] / ref["makespan_s"] - 1.0) <= 0.05, (res["makespan_s"], ref["makespan_s"])


@pytest.mark.slow
def test_pegbar_step_mates_hold_in_the_scene(step_task):
    res = run_cad_task_offline(str(step_task), CadSimConfig(peg_set="h6", seed=2, noise=False, solver=VM))
    assert res["completed"] and len(res["inserted"]) == 5
    asm = read_mates(CAD / "pegbar.step")
    poses = {k: v for k, v in res["part_poses"].items() if k in asm.components}
    for k, (lin, ang) in check_assembly(asm, poses).items():
        assert lin < 1e-4 and ang < 1e-3, (k, lin, ang)


# ------------------------------------------------------------------ meshes
def test_tessellated_peg_is_a_closed_outward_mesh_of_the_right_volume():
    asm = read_mates(CAD / "pegbar.step")
    V, T = tessellate(asm.components["peg1"].brep.part.shape)
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    volume = float(np.sum(np.einsum("ij,ij->i", a, np.cross(b, c)))) / 6.0     # > 0: outward triangles
    assert volume == pytest.approx(np.pi * 0.009995 ** 2 * 0.12, rel=0.01)
    assert V[:, 2].min() == pytest.approx(-0.12) and V[:, 2].max() == pytest.approx(0.0, abs=1e-9)   # part frame, m


def test_stl_files_per_part_shared_by_instances(tmp_path):
    asm = read_mates(CAD / "pegbar.step")
    files = write_part_meshes(asm, tmp_path / "meshes")
    assert set(files) == set(asm.components)
    assert len({files[f"peg{i}"] for i in range(1, 6)}) == 1 and files["block"] != files["peg1"]
    tris = read_stl(files["block"])
    assert tris.shape[1:] == (3, 3) and len(tris) > 50
    lo, hi = tris.reshape(-1, 3).min(axis=0), tris.reshape(-1, 3).max(axis=0)
    assert np.allclose(lo, [0, -0.02, -0.04], atol=1e-6) and np.allclose(hi, [0.25, 0.02, 0], atol=1e-6)
    V, T = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]])
    write_stl(tmp_path / "t.stl", V, T)
    assert np.allclose(read_stl(tmp_path / "t.stl")[0], V)


def test_preview_markers_use_the_meshes(tmp_path):
    pytest.importorskip("visualization_msgs")
    import rospy  # noqa: F401  (genpy time for the stamp)
    from etasl_ros_control.cad.runs.preview import _markers
    asm = read_mates(CAD / "hinge.step")
    files = write_part_meshes(asm, tmp_path)
    poses = {n: c.T_asm_comp for n, c in asm.components.items()}
    arr = _markers(asm, poses, "base_link", rospy.Time(0), files)
    assert [m.type for m in arr.markers] == [10, 10]            # MESH_RESOURCE per part
    door = next(m for m in arr.markers if m.ns == "door")
    assert door.mesh_resource == "file://" + str(files["door"])
    assert door.color.r == pytest.approx(0.9, abs=1e-6)         # the STEP colour
    assert door.pose.position.z == pytest.approx(0.02)


def test_urdf_of_a_step_assembly_uses_the_meshes(tmp_path, capsys):
    from urdf_parser_py.urdf import URDF
    out = tmp_path / "hinge.urdf"
    assert cli([str(CAD / "hinge.step"), "--urdf", str(out)]) == 0
    robot = URDF.from_xml_string(out.read_text())
    assert sorted(link.name for link in robot.links) == ["door", "frame"]
    door = next(link for link in robot.links if link.name == "door")
    fname = door.visual.geometry.filename
    assert fname.startswith("file://") and fname == door.collision.geometry.filename
    assert Path(fname[len("file://"):]).exists()
    j = robot.joints[0]
    assert (j.parent, j.child, j.type) == ("frame", "door", "fixed")
    assert np.allclose(j.origin.xyz, [0, 0, 0.02]) and np.allclose(j.origin.rpy, [0, 0, np.radians(30)])
    assert cli([str(CAD / "box_corner.mates.yaml"), "--urdf", str(tmp_path / "x.urdf")]) == 2
