"""Mate readers: thesis exporter files (calc/read, side file, defaults), neutral format, converter, bad files."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from etasl_ros_control.cad.readers.mate_readers import convert, read_calc, read_mates, read_read
from etasl_ros_control.cad.model.assembly import pose_matrix
from etasl_ros_control.cad.readers.neutral import assembly_to_dict, load_neutral, load_schema, save_neutral
from etasl_ros_control.exceptions import CadImportError

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"
NEUTRAL = sorted(CAD.glob("*.mates.yaml"))


def _same(a, b) -> None:
    assert list(a.components) == list(b.components)
    for n in a.components:
        ca, cb = a.components[n], b.components[n]
        assert np.allclose(ca.T_asm_comp, cb.T_asm_comp, atol=1e-12), n
        assert np.allclose(ca.T_comp_grasp, cb.T_comp_grasp, atol=1e-12), n
        assert ca.fixed == cb.fixed
        assert len(ca.geometry) == len(cb.geometry)
    assert len(a.mates) == len(b.mates)
    for ma, mb in zip(a.mates, b.mates):
        assert (ma.name, ma.type, ma.alignment, ma.flipped) == (mb.name, mb.type, mb.alignment, mb.flipped)
        assert (ma.value is None) == (mb.value is None)
        if ma.value is not None:
            assert ma.value == pytest.approx(mb.value, abs=1e-12)
        for ea, eb in zip(ma.entities, mb.entities):
            assert (ea.component, ea.ref_type) == (eb.component, eb.ref_type)
            assert np.allclose(ea.point, eb.point, atol=1e-12) and np.allclose(ea.direction, eb.direction)
            assert ea.radius1 == pytest.approx(eb.radius1, abs=1e-12)


# ------------------------------------------------------------------ thesis files
def test_calc_reads_mm_as_metres_with_side_file():
    asm = read_calc(CAD / "pegbar_calc.txt")
    assert asm.name == "pegbar" and asm.base == "block"
    assert [c for c in asm.components] == ["block", "peg1", "peg2", "peg3", "peg4", "peg5"]
    assert len(asm.mates) == 10
    conc = asm.mates[0]
    assert conc.type == "concentric" and conc.alignment == "anti_aligned" and conc.can_be_flipped is False
    assert np.allclose(conc.entities[0].point, [0.025, 0.0, -0.010])
    assert conc.entities[0].radius1 == pytest.approx(0.010)
    assert conc.entities[1].radius1 == pytest.approx(0.009995)
    # side file: distances, rotations, grasp frames, geometry
    dist = asm.mates[1]
    assert dist.type == "distance" and dist.value == pytest.approx(0.005) and dist.flipped is False
    peg1 = asm.components["peg1"]
    assert np.allclose(peg1.T_asm_comp[:3, 3], [0.025, 0.0, -0.015])
    assert np.allclose(peg1.T_asm_comp[:3, 2], [0, 0, -1])       # rotation from the side file
    assert np.allclose(peg1.T_comp_grasp[:3, 3], [0, 0, -0.105])
    assert asm.dims == pytest.approx((0.145, 0.04, 0.25))
    # dir line: removal flags of the last mate's second component; insertion is the opposite
    assert asm.removal_flags == ("peg5", (0, 0, 0, 0, 1, 0))
    assert np.allclose(asm.components["peg5"].insertion_direction, [0, 0, -1])
    assert any("peg5" in a and "removal" in a for a in asm.assumptions)


def test_calc_accepts_csharp_e_notation():
    asm = read_calc(CAD / "pegbar_calc.txt")
    text = (CAD / "pegbar_calc.txt").read_text()
    assert "1.2500E+02" in text                      # peg 3 is written in E notation
    c3 = asm.mates[4]
    assert c3.name == "Concentric3"
    assert np.allclose(c3.entities[1].point, [0.125, 0.0, 0.045])


def test_read_txt_gives_the_same_assembly_as_calc():
    _same(read_calc(CAD / "pegbar_calc.txt"), read_read(CAD / "pegbar_read.txt"))


def test_without_side_file_defaults_are_listed(tmp_path):
    shutil.copy(CAD / "pegbar_calc.txt", tmp_path / "pegbar_calc.txt")
    asm = read_mates(tmp_path / "pegbar_calc.txt")
    text = "\n".join(asm.assumptions)
    assert "no side file" in text
    assert "reference part: 'block'" in text
    assert "component 'peg1': rotation identity" in text
    assert "component 'peg1': grasp frame at the component origin" in text
    assert "mate 'Distance1': distance value 0.005 m measured" in text
    assert "mate 'Distance1': flipped = False" in text
    assert asm.mates[1].value == pytest.approx(0.005)
    assert np.allclose(asm.components["peg1"].T_asm_comp[:3, :3], np.eye(3))


def test_explicit_side_file_and_missing_side_file(tmp_path):
    side = yaml.safe_load((CAD / "pegbar_side.yaml").read_text())
    side["mates"]["Distance2"] = {"value": 6.0, "flipped": True}
    side["units"] = {"length": "mm", "angle": "deg"}
    for c in side["components"].values():
        c.pop("geometry", None)
        c.pop("grasp", None)
        if "rotation" in c:
            c["rotation"] = {"rpy": [180, 0, 0]}
    p = tmp_path / "other.yaml"
    p.write_text(yaml.safe_dump(side))
    asm = read_calc(CAD / "pegbar_calc.txt", side=p)
    assert asm.mates[3].value == pytest.approx(0.006) and asm.mates[3].flipped is True
    assert any("differs from the assembled geometry" in a for a in asm.assumptions)
    assert np.allclose(asm.components["peg2"].T_asm_comp[:3, 2], [0, 0, -1])
    with pytest.raises(CadImportError, match="side file not found"):
        read_calc(CAD / "pegbar_calc.txt", side=tmp_path / "nope.yaml")


# ------------------------------------------------------------------ neutral format
@pytest.mark.parametrize("path", NEUTRAL, ids=lambda p: p.name)
def test_shipped_neutral_files_load(path):
    asm = load_neutral(path)
    assert asm.mates and asm.base
    assert sum(c.fixed for c in asm.components.values()) == 1


def test_neutral_mm_and_deg_are_converted():
    asm = load_neutral(CAD / "box_corner.mates.yaml")
    assert asm.components["box"].geometry[0].size == pytest.approx((0.1, 0.08, 0.06))
    G = asm.components["box"].T_comp_grasp
    assert np.allclose(G[:3, 3], [0.05, 0.04, 0.06]) and np.allclose(G[:3, 2], [0, 0, -1])


def test_converter_round_trip_yaml_and_json(tmp_path):
    src = read_calc(CAD / "pegbar_calc.txt")
    for name in ("pegbar.mates.yaml", "pegbar.json"):
        out = tmp_path / name
        asm = convert(CAD / "pegbar_calc.txt", out)
        back = read_mates(out)
        _same(src, back)
        _same(asm, back)
        assert back.assumptions == src.assumptions
        assert back.removal_flags == src.removal_flags
    doc = json.loads((tmp_path / "pegbar.json").read_text())
    import jsonschema
    jsonschema.validate(doc, load_schema())


def test_shipped_pegbar_neutral_matches_the_thesis_files():
    _same(read_calc(CAD / "pegbar_calc.txt"), load_neutral(CAD / "pegbar.mates.yaml"))


def test_save_writes_every_field(tmp_path):
    asm = load_neutral(CAD / "shaft_key_hub.mates.yaml")
    save_neutral(asm, tmp_path / "x.mates.yaml")
    _same(asm, load_neutral(tmp_path / "x.mates.yaml"))
    d = assembly_to_dict(asm)
    assert d["components"][1]["grasp"]["position"] == [0.0, 0.0, 0.01]
    assert np.allclose(pose_matrix(**d["components"][1]["pose"]), asm.components["shaft"].T_asm_comp)


# ------------------------------------------------------------------ bad files
GOOD_LINE = "Concentric1 1 1 False block 0,0,0 4 25,0,-10 0,0,1 10 0"
GOOD_LINE_B = "Concentric1 1 1 False peg1 25,0,-15 4 25,0,45 0,0,-1 10 0"


@pytest.mark.parametrize("line_b, reason", [
    ("Concentric1 9 1 False peg1 25,0,-15 4 25,0,45 0,0,-1 10 0", "unknown mate type 9"),
    ("Concentric1 1 1 False peg1 25,0,-15 8 25,0,45 0,0,-1 10 0", "unknown entity type 8"),
    ("Concentric1 1 5 False peg1 25,0,-15 4 25,0,45 0,0,-1 10 0", "unknown alignment 5"),
    ("Concentric1 1 1 False peg1 25,0,-15 4 25,0,45 0,0,-1 10", "needs 11 fields"),
    ("Concentric1 1 1 False peg1 25,0,-15 4 25,0,4x5 0,0,-1 10 0", "'4x5' is not a number"),
    ("Concentric1 1 1 False peg1 25,0,-15 4 25,0,45 0,0,-1 ten 0", "'ten' is not a number"),
    ("Concentric1 1 1 False peg1 25,0,-15 4 25,0,45 0,0,0 10 0", "zero direction"),
    ("Concentric1 1 1 False peg1 25,0 4 25,0,45 0,0,-1 10 0", "expected 3 comma-separated numbers"),
    ("Concentric1 1 1 Maybe peg1 25,0,-15 4 25,0,45 0,0,-1 10 0", "not True/False"),
    ("Concentric1 1 1 False peg1 25,0,-15 6 25,0,45 0,0,-1 10 0", "'set' (6) is not supported"),
    ("Other 1 1 False peg1 25,0,-15 4 25,0,45 0,0,-1 10 0", "needs two entity lines"),
])
def test_bad_calc_lines_are_rejected_with_line_and_reason(tmp_path, line_b, reason):
    p = tmp_path / "bad_calc.txt"
    p.write_text(f"# comment\n{GOOD_LINE}\n{line_b}\ndir 0 0 0 0 1 0\n")
    with pytest.raises(CadImportError) as ei:
        read_calc(p)
    e = ei.value
    assert e.path == str(p) and e.line == 3
    assert reason in e.reason


@pytest.mark.parametrize("extra, line, reason", [
    ("dims(hwd) 1 2\n", 3, "4 fields"),
    ("dir 0 0 1 0 1\n", 3, "7 fields"),
    ("dir 0 0 2 0 1 0\n", 3, "unknown dir flag 2"),
])
def test_bad_calc_dims_and_dir(tmp_path, extra, line, reason):
    p = tmp_path / "x_calc.txt"
    p.write_text(f"{GOOD_LINE}\n{GOOD_LINE_B}\n{extra}")
    with pytest.raises(CadImportError) as ei:
        read_calc(p)
    assert ei.value.line == line and reason in ei.value.reason


def test_calc_component_with_two_origins(tmp_path):
    p = tmp_path / "x_calc.txt"
    p.write_text(f"{GOOD_LINE}\n{GOOD_LINE_B}\n" + GOOD_LINE.replace("Concentric1", "C2") + "\n"
                 + GOOD_LINE_B.replace("Concentric1", "C2").replace("25,0,-15", "26,0,-15") + "\n")
    with pytest.raises(CadImportError) as ei:
        read_calc(p)
    assert ei.value.line == 4 and "origin" in ei.value.reason


@pytest.mark.parametrize("side, reason", [
    ({"components": {"peg9": {"rotation": {"rpy": [0, 0, 0]}}}}, "unknown component 'peg9'"),
    ({"mates": {"Nope": {"value": 1.0}}}, "unknown mate 'Nope'"),
    ({"base": "table"}, "unknown component 'table'"),
    ({"units": {"length": "inch"}}, "inconsistent units"),
    ({"components": {"peg1": {"insertion_direction": [0, 0, 0]}}}, "zero direction"),
    ({"mates": {"Concentric1": {"value": 1.0}}}, "has no value"),
    ({"colour": "red"}, "unknown key"),
])
def test_bad_side_files(tmp_path, side, reason):
    p = tmp_path / "x_calc.txt"
    p.write_text(f"{GOOD_LINE}\n{GOOD_LINE_B}\n")
    s = tmp_path / "x_side.yaml"
    s.write_text(yaml.safe_dump(side))
    with pytest.raises(CadImportError) as ei:
        read_calc(p)
    assert ei.value.path == str(s) and reason in ei.value.reason
    assert ei.value.line is not None or "units" in reason


def test_read_txt_inconsistent_units_and_bad_codes(tmp_path):
    text = (CAD / "pegbar_read.txt").read_text()
    p = tmp_path / "u_read.txt"
    p.write_text(text.replace("All dimensions are in mm", "All dimensions are in cm"))
    with pytest.raises(CadImportError, match="inconsistent units") as ei:
        read_read(p)
    assert ei.value.line == text.splitlines().index("All dimensions are in mm") + 1
    p.write_text(text.replace("All dimensions are in mm", ""))
    with pytest.raises(CadImportError, match="units cannot be confirmed"):
        read_read(p)
    lines = text.splitlines()
    i = next(k for k, ln in enumerate(lines) if "Type" in ln)
    lines[i] = "  Type          = 12"
    p.write_text("\n".join(lines))
    with pytest.raises(CadImportError, match="unknown mate type 12") as ei:
        read_read(p)
    assert ei.value.line == i + 1
    lines = text.splitlines()
    j = next(k for k, ln in enumerate(lines) if "(i,j,k)" in ln)
    lines[j] = "  (i,j,k)       = (0, 0, 0)"
    p.write_text("\n".join(lines))
    with pytest.raises(CadImportError, match="zero direction"):
        read_read(p)
    lines = text.splitlines()
    k = next(k for k, ln in enumerate(lines) if "Radius 1" in ln)
    lines[k] = "  Radius 1     = 1O"
    p.write_text("\n".join(lines))
    with pytest.raises(CadImportError, match="'1O' is not a number") as ei:
        read_read(p)
    assert ei.value.line == k + 1


def _neutral(tmp_path, mutate) -> Path:
    d = yaml.safe_load((CAD / "plate_two_pins.mates.yaml").read_text())
    mutate(d)
    p = tmp_path / "bad.mates.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


@pytest.mark.parametrize("mutate, reason", [
    (lambda d: d["mates"][1].update(type="glued"), "is not one of"),
    (lambda d: d["mates"][1]["entities"][1].update(component="lid"), "unknown component 'lid'"),
    (lambda d: d["mates"][1]["entities"][0].update(direction=[0, 0, 0]), "zero direction"),
    (lambda d: d["mates"][1]["entities"][0].update(point=[0.03, 0.0, "a"]), "is not of type 'number'"),
    (lambda d: d["mates"][1]["entities"].pop(), "is too short"),
    (lambda d: d.update(units={"length": "m", "angle": "rad"}) or d["components"][1]["pose"].update(
        position=[80.0, 0.0, 0.0]), "inconsistent units"),
    (lambda d: d.update(units={"length": "furlong"}), "is not one of"),
    (lambda d: d["components"][0].pop("fixed"), "no component is fixed"),
    (lambda d: d["mates"].append({"name": "D", "type": "distance", "entities": d["mates"][0]["entities"]}),
     "without a value"),
    (lambda d: d["mates"].append({"name": "T", "type": "tangent", "entities": d["mates"][0]["entities"]}),
     "not supported"),
])
def test_bad_neutral_files(tmp_path, mutate, reason):
    p = _neutral(tmp_path, mutate)
    with pytest.raises(CadImportError) as ei:
        load_neutral(p)
    assert ei.value.path == str(p) and reason in ei.value.reason
    assert ei.value.line is not None


def test_bad_file_is_not_half_converted(tmp_path):
    p = _neutral(tmp_path, lambda d: d["mates"][2]["entities"][1].update(component="lid"))
    out = tmp_path / "out.mates.yaml"
    with pytest.raises(CadImportError):
        convert(p, out)
    assert not out.exists()


def test_unknown_file_kind_and_unreadable(tmp_path):
    with pytest.raises(CadImportError, match="unknown mate file kind"):
        read_mates(tmp_path / "a.iges")
    with pytest.raises(CadImportError, match="cannot read"):
        read_mates(tmp_path / "missing_calc.txt")
    (tmp_path / "x.yaml").write_text("a: [1, 2\n")
    with pytest.raises(CadImportError, match="not valid YAML") as ei:
        read_mates(tmp_path / "x.yaml")
    assert ei.value.line is not None
