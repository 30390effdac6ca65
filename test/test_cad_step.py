"""STEP assemblies: the reader (tree, placements, features, units), mate inference (each kind, tolerances,
ambiguous cases), the side file (mates by name), the converter and the shipped files."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from cad_steps import CAD, copy_shipped, make_step, write
from etasl_ros_control.cad.analysis.dof_analysis import analyse, format_report
from etasl_ros_control.cad.readers.inference import Tolerances, infer_mates
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.readers.neutral import load_neutral
from etasl_ros_control.cad.readers.step_import import read_step_mates
from etasl_ros_control.cad.readers.step_reader import read_step
from etasl_ros_control.exceptions import CadImportError
from etasl_ros_control.nodes.cad_to_task import run as cli

ms = make_step
SHIPPED = sorted(CAD.glob("*.step"))


def _pair_lines(text: str) -> list[str]:
    return sorted(re.sub(r"(DOF left \d+).*", r"\1", ln.strip()) for ln in text.splitlines()
                  if re.match(r"^ *\S.* -> .*: DOF removed \d+, DOF left \d+", ln))


# ------------------------------------------------------------------ reader
def test_reader_gives_tree_names_placements_and_features_in_metres():
    a = read_step(CAD / "pegbar.step")
    assert list(a.components) == ["block"] + [f"peg{i}" for i in range(1, 6)]
    assert len({id(c.part) for c in a.components.values()}) == 2          # five instances of one part 'peg'
    T = a.components["peg3"].T_asm_comp
    assert np.allclose(T[:3, 3], [0.125, 0.0, -0.015])
    assert np.allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]))              # peg z down into the hole
    block = a.components["block"].part
    wall = block.by_label("hole2_wall")[0]
    assert wall.kind == "cylinder" and wall.hole and wall.radius1 == pytest.approx(0.01)
    assert np.allclose(wall.point, [0.075, 0, -0.01]) and abs(abs(wall.direction[2]) - 1) < 1e-12
    bottom = block.by_label("hole2_bottom")[0]
    assert bottom.kind == "plane" and np.allclose(bottom.direction, [0, 0, 1])   # out of the material
    side = a.components["peg1"].part.by_label("side")[0]
    assert side.kind == "cylinder" and side.hole is False and side.radius1 == pytest.approx(0.009995)
    assert a.components["peg1"].color == pytest.approx((0.9, 0.5, 0.1), abs=1e-6)
    circles = [f for f in a.components["peg1"].part.features if f.kind == "circle"]
    assert len(circles) == 2 and all(f.radius1 == pytest.approx(0.009995) for f in circles)


def test_reader_converts_the_file_unit(tmp_path):
    """The same assembly written in metres and in inches reads back identically (in m)."""
    ref = read_step(CAD / "hinge.step")
    for unit in ("M", "INCH"):
        p = ms.make("hinge", tmp_path, file_name=f"hinge_{unit}.step", unit=unit)
        text = p.read_text()
        assert ("INCH" in text) == (unit == "INCH")
        a = read_step(p)
        for n, c in ref.components.items():
            assert np.allclose(a.components[n].T_asm_comp, c.T_asm_comp, atol=1e-9), (unit, n)
            fa = sorted((f.kind, tuple(np.round(f.point, 7))) for f in a.components[n].part.faces())
            fr = sorted((f.kind, tuple(np.round(f.point, 7))) for f in c.part.faces())
            assert fa == fr, unit


def test_shipped_files_are_what_make_step_makes(tmp_path):
    for p in SHIPPED:
        q = ms.make(p.stem, tmp_path)
        a, b = read_step(p), read_step(q)
        assert list(a.components) == list(b.components)
        for n in a.components:
            assert np.allclose(a.components[n].T_asm_comp, b.components[n].T_asm_comp, atol=1e-12)
            ka = [(f.kind, f.label, tuple(np.round(f.point, 9))) for f in a.components[n].part.features]
            kb = [(f.kind, f.label, tuple(np.round(f.point, 9))) for f in b.components[n].part.features]
            assert ka == kb, (p.name, n)


def test_reader_rejects_files_that_are_no_assembly(tmp_path):
    one = write(tmp_path / "one.step", "one", [("b", ms.box((0, 0, 0), (10, 10, 10)))],
                [("b", "b", np.eye(4))])
    with pytest.raises(CadImportError, match="at least 2 parts"):
        read_step(one)
    (tmp_path / "empty.step").write_text("")
    with pytest.raises(CadImportError, match="not a STEP file"):
        read_step(tmp_path / "empty.step")
    with pytest.raises(CadImportError, match="cannot read"):
        read_step(tmp_path / "missing.step")


# ------------------------------------------------------------------ inference: the shipped files
@pytest.mark.parametrize("name,kinds,removed,left", [
    ("pegbar", {"concentric": 5}, 4, 2),                          # without its side file: depth open
    ("shaft_key_hub", {"concentric": 1, "coincident": 3}, 6, 0),  # bore, collar face, both key sides
    ("box_corner", {"coincident": 3}, 6, 0),
    ("plate_two_pins", {"concentric": 2, "coincident": 1}, 6, 0),
    ("hinge", {"concentric": 1, "coincident": 1}, 5, 1),          # the knuckles' outer shafts: no mate
    ("ball_socket", {"concentric": 1}, 3, 3),
])
def test_inferred_mates_of_the_shipped_assemblies(tmp_path, name, kinds, removed, left):
    asm = read_step_mates(copy_shipped(name, tmp_path, with_side=False))
    got: dict[str, int] = {}
    for m in asm.mates:
        got[m.type] = got.get(m.type, 0) + 1
    assert got == kinds
    rep = analyse(asm)
    assert {(p.removed, p.left) for p in rep.pairs} == {(removed, left)}
    assert not rep.unsatisfied                                   # the contacts hold in the assembled state


def test_pegbar_step_dof_report_equals_the_thesis_files():
    out_step = format_report(analyse(read_mates(CAD / "pegbar.step")))
    out_calc = format_report(analyse(read_mates(CAD / "pegbar_calc.txt")))
    assert _pair_lines(out_step) == _pair_lines(out_calc) and len(_pair_lines(out_step)) == 5


def test_hinge_leaves_the_rotation_about_the_pintle():
    rep = analyse(read_mates(CAD / "hinge.step"))
    assert rep.pairs[0].free_motions == ["rotation z"]


def test_fit_clearance_is_reported(tmp_path):
    mates = infer_mates(read_step(CAD / "plate_two_pins.step"))
    conc = [m for m in mates if m.mate.type == "concentric"]
    assert len(conc) == 2 and all("diameter 10.100 / 10.000 mm: clearance 0.100 mm" in m.note for m in conc)
    assert all(0.5 < m.confidence <= 1.0 for m in mates)


# ------------------------------------------------------------------ inference: kinds and tolerances
def _peg_in_hole(tmp_path, peg_r: float, hole_r: float = 10.0, name: str = "fit") -> Path:
    block = ms.cut(ms.box((-20, -20, -30), (20, 20, 0)), ms.cyl(hole_r, -20, 1))
    peg = ms.fuse(ms.cyl(peg_r, -20, 40), ms.cyl(15, 40, 50))          # a head resting on the block
    return write(tmp_path / f"{name}.step", name, [("block", block), ("peg", peg)],
                 [("block", "block", np.eye(4)), ("peg", "peg", ms.pose(xyz=(0, 0, -40)))])


@pytest.mark.parametrize("peg_r,kind", [(9.8, "clearance 0.400"), (9.995, "clearance 0.010"),
                                        (10.0, "line to line"), (10.004, "interference 0.008")])
def test_fits_within_the_tolerances_are_concentric(tmp_path, peg_r, kind):
    mates = infer_mates(read_step(_peg_in_hole(tmp_path, peg_r)))
    conc = [m for m in mates if m.mate.type == "concentric"]
    assert len(conc) == 1 and kind in conc[0].note
    assert [m.mate.type for m in mates].count("coincident") == 1          # the head on the block's top


@pytest.mark.parametrize("peg_r", [9.4, 10.02])
def test_fits_beyond_the_tolerances_are_no_mate(tmp_path, peg_r):
    """0.6 mm radial clearance (> fit 0.5 mm) or 0.02 mm interference (> 0.01 mm): not a fit."""
    mates = infer_mates(read_step(_peg_in_hole(tmp_path, peg_r)))
    assert [m.mate.type for m in mates] == ["coincident"]


def test_tolerances_are_parameters(tmp_path):
    step = read_step(_peg_in_hole(tmp_path, 9.4))
    assert any(m.mate.type == "concentric" for m in infer_mates(step, Tolerances(fit=1e-3)))


def test_plane_contact_needs_coplanar_faces_and_overlap(tmp_path):
    base = ms.box((0, 0, -10), (100, 100, 0))
    near = write(tmp_path / "gap.step", "gap", [("base", base), ("b", ms.box((0, 0, 0), (10, 10, 10)))],
                 [("base", "base", np.eye(4)), ("b", "b", ms.pose(xyz=(20, 20, 0.05)))])     # 0.05 mm above
    assert infer_mates(read_step(near)) == []
    assert len(infer_mates(read_step(near), Tolerances(distance=1e-4))) == 1
    beside = write(tmp_path / "beside.step", "beside", [("base", base), ("b", ms.box((0, 0, -10), (10, 10, 0)))],
                   [("base", "base", np.eye(4)), ("b", "b", ms.pose(xyz=(100, 0, 0)))])    # side by side
    mates = infer_mates(read_step(beside))
    assert [m.mate.type for m in mates] == ["coincident"]                 # the touching side faces only
    assert np.allclose(np.abs(mates[0].mate.entities[0].direction), [1, 0, 0])


def test_tangent_cylinder_and_sphere_on_a_plane(tmp_path):
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt
    roller = BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(0, 0, 0), gp_Dir(1, 0, 0)), 5.0, 40.0).Shape()
    p = write(tmp_path / "roller.step", "roller", [("table", ms.box((-50, -50, -10), (50, 50, 0))),
                                                   ("roller", roller), ("ball", ms.sphere(4.0))],
              [("table", "table", np.eye(4)), ("roller", "roller", ms.pose(xyz=(-20, 0, 5))),
               ("ball", "ball", ms.pose(xyz=(0, 30, 4)))])
    asm = read_step_mates(p)
    assert [(m.type, m.components) for m in asm.mates] == [("tangent", ("table", "roller")),
                                                           ("tangent", ("table", "ball"))]
    rep = {(r.reference, r.moving): r for r in analyse(asm).pairs}
    assert rep[("table", "roller")].removed == 2 and rep[("table", "ball")].removed == 1


def test_conical_seat_gives_axis_and_apex(tmp_path):
    seat = ms.cut(ms.box((-20, -20, -30), (20, 20, 0)), ms.cone(5, 10, -20, 0))
    taper = ms.cone(6.25, 10, -15, 0)           # the same cone surface, its end 5 mm above the seat's bottom
    p = write(tmp_path / "taper.step", "taper", [("seat", seat), ("taper", taper)],
              [("seat", "seat", np.eye(4)), ("taper", "taper", np.eye(4))])
    asm = read_step_mates(p)
    assert sorted(m.type for m in asm.mates) == ["coincident", "concentric"]
    pr = analyse(asm).pairs[0]
    assert (pr.removed, pr.left) == (5, 1) and pr.free_motions == ["rotation z"]


def test_aligned_bores_without_contact_are_a_low_confidence_concentric(tmp_path):
    base = ms.cut(ms.box((-30, -30, -10), (30, 30, 0)), ms.cyl(4, -11, 1))
    plate = ms.cut(ms.box((-20, -20, 0), (20, 20, 5)), ms.cyl(4, -1, 6))
    mates = infer_mates(read_step(write(tmp_path / "bores.step", "bores", [("base", base), ("plate", plate)],
                                        [("base", "base", np.eye(4)), ("plate", "plate", np.eye(4))])))
    conc = [m for m in mates if m.mate.type == "concentric"]
    assert len(conc) == 1 and conc[0].confidence == 0.5 and "no contact" in conc[0].note


def test_a_part_touching_nothing_is_an_error(tmp_path):
    p = write(tmp_path / "apart.step", "apart", [("a", ms.box((0, 0, 0), (10, 10, 10))),
                                                 ("b", ms.box((0, 0, 0), (10, 10, 10)))],
              [("a", "a", np.eye(4)), ("b", "b", ms.pose(xyz=(0, 0, 20)))])
    with pytest.raises(CadImportError, match="'b' touches no other part"):
        read_step_mates(p)


# ------------------------------------------------------------------ side file: mates by name
def _side(tmp_path: Path, step: Path, text: str) -> Path:
    p = step.with_name(step.name + ".yaml")
    p.write_text(text)
    return p


def test_mates_by_name_select_by_label_kind_point_and_circle_centre(tmp_path):
    step = copy_shipped("pegbar", tmp_path, with_side=False)
    _side(tmp_path, step, """units: {length: mm}
mates:
  - {name: D1, type: distance, entities: [{component: block, face: hole1_bottom},
                                          {component: peg1, kind: circle, point: [25, 0, -15]}]}
  - {name: D2, type: distance, entities: [{component: block, kind: plane, point: [75, 3, -20]},
                                          {component: peg2, kind: circle, point: [84.995, 0, -15]}]}
""")
    asm = read_step_mates(step)
    d1, d2 = [m for m in asm.mates if m.type == "distance"]
    for m in (d1, d2):
        assert m.value == pytest.approx(0.005) and m.entities[1].ref_type == "circle"   # measured
        assert m.entities[0].ref_type == "plane" and np.allclose(m.entities[0].direction, [0, 0, 1])
    assert any("value 0.005 m measured" in a for a in asm.assumptions)
    pairs = {(p.reference, p.moving): p for p in analyse(asm).pairs}
    assert pairs[("block", "peg1")].removed == 5 and pairs[("block", "peg3")].removed == 4


@pytest.mark.parametrize("entity,reason", [
    ("{component: block, face: hole9_bottom}", r"no face labelled 'hole9_bottom'; its face labels: hole1_bottom"),
    ("{component: block, kind: plane, point: [0, 20, 0]}", r"ambiguous, face \d+ .* and face \d+"),
    ("{component: block, kind: sphere, point: [25, 0, -20]}", r"no sphere of 'block' within"),
    ("{component: block, kind: plane, point: [25, 0, -25]}", r"no plane .* nearest: face"),
    ("{component: bar, face: top}", r"unknown component 'bar'"),
    ("{component: block, face: top, kind: plane}", r"exactly one of face, edge, kind"),
    ("{component: block, kind: plane, point: [.inf, 0, 0]}", r"non-finite"),
])
def test_bad_selectors_are_errors_at_their_line(tmp_path, entity, reason):
    step = copy_shipped("pegbar", tmp_path, with_side=False)
    side = _side(tmp_path, step, f"""units: {{length: mm}}
mates:
  - name: D1
    type: distance
    entities:
      - {entity}
      - {{component: peg1, kind: circle, point: [25, 0, -15]}}
""")
    with pytest.raises(CadImportError, match=reason) as ei:
        read_step_mates(step)
    assert ei.value.path == str(side) and ei.value.line == 6


@pytest.mark.parametrize("text,line,reason", [
    ("units: {length: cm}\n", 1, "units must be"),
    ("base: bar\n", 1, "unknown component 'bar'"),
    ("components:\n  peg1: {grasp: {position: [0, 0, nan]}}\n", 2, "expected 3 numbers|non-finite"),
    ("mates:\n  - {name: A, type: glued, entities: []}\n", 2, "unknown type 'glued'"),
    ("mates:\n  - {name: A, type: parallel, entities: [{component: block, face: top}, "
     "{component: peg1, face: tip}]}\n  - {name: A, type: parallel, entities: [{component: block, face: top}, "
     "{component: peg2, face: tip}]}\n", 3, r"named twice \(lines 2 and 3\)"),
    ("ignore: [Nope1]\n", 1, "no inferred mate 'Nope1'"),
    ("tolerances: {fit: -1}\n", 1, "must be > 0"),
    ("base: block\nbase: peg1\n", 2, r"given twice \(lines 1 and 2\)"),
])
def test_bad_side_files(tmp_path, text, line, reason):
    step = copy_shipped("pegbar", tmp_path, with_side=False)
    _side(tmp_path, step, text)
    with pytest.raises(CadImportError, match=reason) as ei:
        read_step_mates(step)
    assert ei.value.line == line


def test_ignore_and_replace_inferred_mates(tmp_path):
    step = copy_shipped("plate_two_pins", tmp_path)
    _side(tmp_path, step, """ignore: [Concentric2]
mates:
  - {name: Coincident1, type: parallel, entities: [{component: base, kind: plane, point: [0, 0, 0]},
                                                   {component: plate, kind: plane, point: [0.08, 0, 0]}]}
""")
    asm = read_step_mates(step)
    assert [(m.name, m.type) for m in asm.mates] == [("Concentric1", "concentric"), ("Coincident1", "parallel")]
    assert any("Concentric2" in a and "ignored" in a for a in asm.assumptions)
    assert any("Coincident1: replaced" in a for a in asm.assumptions)


def test_side_file_grasp_and_base(tmp_path):
    asm = read_mates(CAD / "pegbar.step")
    assert asm.base == "block" and asm.components["block"].fixed
    assert np.allclose(asm.components["peg2"].T_comp_grasp[:3, 3], [0, 0, -0.105])


# ------------------------------------------------------------------ converter
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
@pytest.mark.slow
def test_cli_converts_every_shipped_step_file(tmp_path, capsys, path):
    import py_compile
    out = tmp_path / "task.py"
    assert cli([str(path), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert _pair_lines(text) and "Insertion directions" in text
    py_compile.compile(str(out), doraise=True)


def test_neutral_file_from_step_round_trips(tmp_path, capsys):
    out = tmp_path / "hinge.mates.yaml"
    assert cli([str(CAD / "hinge.step"), "--neutral", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    assert [m["type"] for m in doc["mates"]] == ["concentric", "coincident"]
    assert any("inferred mate Concentric1" in a for a in doc["assumptions"])
    a, b = read_mates(CAD / "hinge.step"), load_neutral(out)
    assert _pair_lines(format_report(analyse(a))) == _pair_lines(format_report(analyse(b)))
    for ma, mb in zip(a.mates, b.mates):
        for ea, eb in zip(ma.entities, mb.entities):
            assert np.allclose(ea.point, eb.point, atol=1e-12) and ea.radius1 == pytest.approx(eb.radius1)
    assert math.isclose(a.components["door"].T_asm_comp[0, 1], b.components["door"].T_asm_comp[0, 1], abs_tol=1e-12)


def test_absurd_coordinates_are_judged_in_the_file_unit(tmp_path):
    """4e4 inch (1016 m) is beyond 1e6 mm; 4e4 in a millimetre file (40 m) is not."""
    import re as _re
    from etasl_ros_control.cad.readers.step_reader import check_step_syntax
    for unit, bad in (("INCH", True), ("MM", False)):
        p = ms.make("hinge", tmp_path, file_name=f"h_{unit}.step", unit=unit)
        text = p.read_text()
        k = next(i for i, t in enumerate(text.splitlines()) if "CARTESIAN_POINT" in t and "(0.,0.,0.)" not in t)
        lines = text.splitlines(keepends=True)
        lines[k] = _re.sub(r"\(([-0-9.E+]+),", "(4.E+04,", lines[k], count=1)
        if bad:
            with pytest.raises(CadImportError, match="beyond") as ei:
                check_step_syntax(str(p), "".join(lines))
            assert ei.value.line == k + 1
        else:
            check_step_syntax(str(p), "".join(lines))
