"""DOF analysis, direction heuristic, task generation (free-floating convergence, kinematic check) and the CLI."""
from __future__ import annotations

import dataclasses
import py_compile
import runpy
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import requires_ros

from etasl_ros_control import geometric3 as g3
from etasl_ros_control.cad.analysis.dof_analysis import analyse, format_report, mate_call
from etasl_ros_control.cad.analysis.directions import aabb, assembly_directions, overlaps
from etasl_ros_control.cad.model.geometry import check_assembly
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.model.assembly import Assembly, Component, Mate, MateEntity
from etasl_ros_control.cad.runs.sequence import run_offline
from etasl_ros_control.cad.generation.task_generation import generate_task
from etasl_ros_control.limits import JointLimitsArrays
from etasl_ros_control.rotations import rpy_to_matrix
from etasl_ros_control.nodes.cad_to_task import run as cli
from etasl_ros_control.solver import SolverConfig, TaskSolver
from etasl_ros_control.task import TaskContext
from etasl_ros_control.taskfile import load_task_file

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"
EXAMPLES = sorted(CAD.glob("*.mates.yaml")) + sorted(CAD.glob("*_calc.txt"))


# ------------------------------------------------------------------ DOF reports
def _pair(rep, moving):
    return next(p for p in rep.pairs if p.moving == moving)


def test_dof_pegbar():
    rep = analyse(read_mates(CAD / "pegbar.mates.yaml"))
    assert [p.moving for p in rep.pairs] == [f"peg{i}" for i in range(1, 6)]
    for p in rep.pairs:
        assert (p.reference, p.removed, p.left, p.redundant, p.conflicting) == ("block", 5, 1, 0, [])
        assert p.free_motions == ["rotation z"]
        assert [m.function for m in p.mates] == ["Concentric", "Distance_point_plane"]
    assert rep.unsatisfied == []


def test_dof_shaft_key_hub_and_box_corner():
    for f, mov in (("shaft_key_hub", "shaft"), ("box_corner", "box")):
        p = _pair(analyse(read_mates(CAD / f"{f}.mates.yaml")), mov)
        assert (p.removed, p.left, p.redundant, p.conflicting) == (6, 0, 3, [])


def test_dof_plate_two_pins_is_reported_over_constrained():
    rep = analyse(read_mates(CAD / "plate_two_pins.mates.yaml"))
    p = _pair(rep, "plate")
    assert (p.removed, p.left) == (6, 0)
    assert p.over_constrained and p.redundant == 5 and p.conflicting == []
    c2 = next(m for m in p.mates if m.name == "Concentric2")
    assert (c2.rank, c2.unique) == (4, 1)      # the second pin only adds the rotation about z
    text = format_report(rep)
    assert "DOF removed 6, DOF left 0" in text and "over-constrained: 5 redundant" in text


def _asm(mtype: str, ea: tuple, eb: tuple, value=None, alignment="closest") -> Assembly:
    comps = {"a": Component("a", np.eye(4), fixed=True), "b": Component("b", np.eye(4))}
    ents = (MateEntity("a", *ea), MateEntity("b", *eb))
    return Assembly("t", comps, [Mate("m", mtype, alignment, False, ents, value)])


P0, Z, X = np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])


@pytest.mark.parametrize("mtype, ea, eb, value, fn", [
    ("coincident", ("point", P0, np.zeros(3)), ("point", P0, np.zeros(3)), None, "Coincident_point_point"),
    ("coincident", ("plane", P0, Z), ("point", P0, np.zeros(3)), None, "Coincident_point_plane"),
    ("coincident", ("line", P0, Z), ("point", P0, np.zeros(3)), None, "Coincident_point_line"),
    ("coincident", ("plane", P0, Z), ("line", P0, X), None, "Coincident_line_plane"),
    ("coincident", ("plane", P0, Z), ("plane", P0, -Z), None, "Coincident_plane_plane"),
    ("concentric", ("cylinder", P0, Z, 0.01), ("cylinder", P0, Z, 0.01), None, "Concentric"),
    ("parallel", ("plane", P0, Z), ("plane", X, Z), None, "Parallel_plane_plane"),
    ("parallel", ("plane", P0, Z), ("line", X, X), None, "Parallel_line_plane"),
    ("perpendicular", ("line", P0, Z), ("line", P0, X), None, "Perpendicular_line_line"),
    ("perpendicular", ("plane", P0, Z), ("line", P0, Z), None, "Perpendicular_line_plane"),
    ("distance", ("point", P0, np.zeros(3)), ("point", 0.1 * X, np.zeros(3)), 0.1, "Distance_point_point"),
    ("distance", ("plane", P0, Z), ("point", 0.1 * Z, np.zeros(3)), 0.1, "Distance_point_plane"),
    ("distance", ("plane", P0, Z), ("plane", 0.1 * Z, Z), 0.1, "Distance_plane_plane"),
    ("distance", ("line", P0, Z), ("line", 0.1 * X, Z), 0.1, "Distance_line_line"),
    ("tangent", ("plane", P0, Z), ("cylinder", 0.01 * Z, X, 0.01), None, "Tangent_plane_cylinder"),
    ("tangent", ("plane", P0, Z), ("sphere", 0.01 * Z, np.zeros(3), 0.01), None, "Tangent_plane_sphere"),
    ("angle", ("plane", P0, Z), ("plane", P0, np.array([0.0, np.sin(0.5), np.cos(0.5)])), 0.5,
     "Angle_plane_plane"),
])
def test_dof_from_jacobian_rank_agrees_with_geometric3_table(mtype, ea, eb, value, fn):
    asm = _asm(mtype, ea, eb, value)
    assert mate_call(asm.mates[0]).function == fn
    p = analyse(asm).pairs[0]
    assert p.removed == g3.MATES[fn].dof == p.mates[0].rank
    assert p.left == 6 - p.removed and p.conflicting == []


def test_conflicting_mates_are_reported():
    asm = read_mates(CAD / "plate_two_pins.mates.yaml")
    m = asm.mates[2]
    e = m.entities[1]
    asm.mates[2] = dataclasses.replace(m, entities=(m.entities[0], dataclasses.replace(
        e, point=e.point + np.array([0.001, 0.0, 0.0]))))      # hole 2 is 1 mm off its pin
    p = _pair(analyse(asm), "plate")
    assert set(p.conflicting) == {"Concentric1", "Concentric2"}
    assert p.residual_after_fit == pytest.approx(0.0005, rel=1e-3)


def test_conflicting_plate_task_stays_solvable(tmp_path):
    asm = read_mates(CAD / "plate_two_pins.mates.yaml")
    m = asm.mates[2]
    e = m.entities[1]
    asm.mates[2] = dataclasses.replace(m, entities=(m.entities[0], dataclasses.replace(
        e, point=e.point + np.array([0.001, 0.0, 0.0]))))
    res, dirs, W, goal = _run_free(asm, tmp_path / "task.py", seed=5)
    assert res.completed, res.failed_step           # soft mates: a least-squares fit, no failed solve
    poses = dict(res.trajectory[-1][2])
    poses[asm.base] = W
    errs = check_assembly(asm, poses)
    assert errs["0:Coincident1"][0] < 1e-4
    assert errs["1:Concentric1"][0] + errs["2:Concentric2"][0] == pytest.approx(0.001, abs=1e-4)


# ------------------------------------------------------------------ directions
def test_directions_per_example():
    exp = {"shaft_key_hub": {"shaft": [0, 0, -1]}, "plate_two_pins": {"plate": [0, 0, -1]},
           "box_corner": {"box": -np.ones(3) / np.sqrt(3)},
           "pegbar": {f"peg{i}": [0, 0, -1] for i in range(1, 6)}}
    for name, want in exp.items():
        dirs, notes = assembly_directions(read_mates(CAD / f"{name}.mates.yaml"))
        for part, d in want.items():
            assert np.allclose(dirs[part].insertion, d), (name, part)
            assert dirs[part].checked and dirs[part].standoff > 0
    dirs, _ = assembly_directions(read_mates(CAD / "shaft_key_hub.mates.yaml"))
    assert dirs["shaft"].standoff >= 0.06 + 0.02 - 1e-9       # the shaft leaves the bore before line-up


def test_direction_into_a_part_is_rejected():
    from etasl_ros_control.exceptions import CadImportError
    asm = read_mates(CAD / "plate_two_pins.mates.yaml")
    asm.components["plate"].insertion_direction = np.array([0.0, 0.0, 1.0])   # removal through the base
    with pytest.raises(CadImportError, match="crosses another part"):
        assembly_directions(asm)


# ------------------------------------------------------------------ generated tasks converge
def _run_free(asm: Assembly, task_path: Path, seed: int):
    dirs, notes = assembly_directions(asm)
    task_path.write_text(generate_task(asm, dirs, analyse(asm), asm.assumptions + notes))
    py_compile.compile(str(task_path), doraise=True)
    ctx = TaskContext([])
    load_task_file(ctx, str(task_path), mode="free")
    e = np.zeros(0)
    solver = TaskSolver(ctx, JointLimitsArrays([], e, e, e, e), 0.004, SolverConfig(codegen=False))
    rng = np.random.default_rng(seed)
    W = np.eye(4)
    W[:3, :3] = rpy_to_matrix([0.0, 0.0, rng.uniform(-1, 1)])
    W[:3, 3] = [0.5, 0.1, 0.05]
    solver.set_input(asm.base + "_frame", W)
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    goal = {}
    for p in asm.moving():
        T = W @ Tb_inv @ asm.components[p].T_asm_comp
        goal[p] = T
        rem = W[:3, :3] @ Tb_inv[:3, :3] @ -dirs[p].insertion
        S = T.copy()
        S[:3, 3] += rem * 0.25 + rng.uniform(-0.05, 0.05, 3)       # above the assembly, clear of it
        S[:3, :3] = rpy_to_matrix(rng.uniform(-0.3, 0.3, 3)) @ T[:3, :3]
        solver.set_input(p + "_frame", S)
    solver.start(e, 0.0)
    seq = runpy.run_path(str(task_path), init_globals={"mode": "free"})["SEQUENCE"]
    res = run_offline(solver, seq, asm.moving(), step_timeout=20.0)
    assert solver.stats["failed_solves"] == 0
    return res, dirs, W, goal


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_generated_task_converges_free_floating(tmp_path, path):
    asm = read_mates(path)
    res, dirs, W, goal = _run_free(asm, tmp_path / "task.py", seed=3)
    assert res.completed, res.failed_step
    poses = dict(res.trajectory[-1][2])
    poses[asm.base] = W
    for k, (lin, ang) in check_assembly(asm, poses).items():   # geometric check, not the rows
        assert lin < 1e-4 and ang < 1e-3, k
    # approach without crossing a part; insertion along the free direction
    Tb = asm.components[asm.base].T_asm_comp
    base_boxes = aabb(asm.components[asm.base])            # checked in the assembly frame
    Tb_inv = np.linalg.inv(Tb)
    to_asm = Tb @ np.linalg.inv(W)
    placed: list[str] = []
    for t, group, ps in res.trajectory:
        part, phase = group.rsplit("_", 1)
        if phase == "insert" and part not in placed:
            placed.append(part)
        if phase in ("lift", "approach", "lineup") and asm.components[part].geometry:
            others = base_boxes + [b for q in placed if q != part for b in aabb(asm.components[q], to_asm @ ps[q])]
            assert not overlaps(aabb(asm.components[part], to_asm @ ps[part]), others), (group, t)
        if phase == "insert":
            ins = W[:3, :3] @ Tb_inv[:3, :3] @ dirs[part].insertion
            off = ps[part][:3, 3] - goal[part][:3, 3]
            assert np.linalg.norm(off - ins * np.dot(off, ins)) < 1e-3, (group, t)


# ------------------------------------------------------------------ CLI
@pytest.mark.parametrize("path", EXAMPLES + [CAD / "pegbar_read.txt"], ids=lambda p: p.name)
def test_cli_writes_a_compiling_task(tmp_path, capsys, path):
    out = tmp_path / "task.py"
    out.write_text("old content")
    assert cli([str(path), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "DOF removed" in text and "DOF left" in text and "Assumptions:" in text
    assert "old content" not in out.read_text()
    py_compile.compile(str(out), doraise=True)


def test_cli_neutral_and_bad_file(tmp_path, capsys):
    shutil.copy(CAD / "pegbar_calc.txt", tmp_path / "pegbar_calc.txt")
    assert cli([str(tmp_path / "pegbar_calc.txt"), "--neutral", str(tmp_path / "p.mates.yaml")]) == 0
    assert "no side file" in capsys.readouterr().out
    assert read_mates(tmp_path / "p.mates.yaml").name == "pegbar"
    bad = tmp_path / "bad_calc.txt"
    bad.write_text("Mate1 7 0 False a 0,0,0 3 0,0,0 0,0,1 0 0\n")
    assert cli([str(bad), "-o", str(tmp_path / "t.py")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:1: unknown mate type 7" in err
    assert not (tmp_path / "t.py").exists()


@requires_ros
def test_rosrun_cad_to_task(tmp_path):
    out = tmp_path / "pegbar_task.py"
    r = subprocess.run(["rosrun", "etasl_ros_control", "cad_to_task", str(CAD / "pegbar_calc.txt"), "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("DOF removed 5, DOF left 1") == 5
    py_compile.compile(str(out), doraise=True)
