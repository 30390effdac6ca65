"""Assembly planning from STEP assemblies of several parts (issue 25): removal directions from contacts and OCC
sweeps, the disassembly order, the base part, the JSON report, and every free DOF driven to its CAD value.

Real OCC reader and sweeps; the generated task runs on the real solver (free-floating parts)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.cad.analysis.pipeline import import_assembly
from etasl_ros_control.cad.runs.sim_run import run_free_assembly
from etasl_ros_control.nodes.cad_to_task import run

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"
sys.path.insert(0, str(CAD))
import make_step  # noqa: E402

KEYS = {"parts", "base", "pairs", "removal_directions", "blocked_by", "sequence", "precedence", "goals"}

# assembly -> (expected order, precedences that must be there)
EXPECTED = {
    "shaft_rings": (["shaft", "ring1", "ring2", "ring3"], [("ring1", "ring2"), ("ring2", "ring3")]),
    "pins_lid": (["base", "pin1", "pin2", "lid"], [("pin1", "lid"), ("pin2", "lid")]),
    "bracket_cover": (["plate", "bracket", "pin1", "pin2", "cover"],
                      [("bracket", "pin1"), ("bracket", "pin2"), ("pin1", "cover"), ("pin2", "cover")]),
    "lug_hinge": (["base", "leaf", "pin"], [("leaf", "pin")]),
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_expected_order_and_report(tmp_path, capsys, name):
    out = tmp_path / f"{name}.json"
    assert run([str(CAD / f"{name}.step"), "-o", str(tmp_path / "t.py"), "--report-json", str(out)]) == 0
    rep = json.loads(out.read_text())
    assert set(rep) == KEYS
    seq, prec = EXPECTED[name]
    assert rep["sequence"] == seq and rep["base"] == seq[0] and sorted(rep["parts"]) == sorted(seq)
    have = {tuple(p) for p in rep["precedence"]}
    assert set(prec) <= have
    pos = {p: i for i, p in enumerate(rep["sequence"])}
    assert all(pos[a] < pos[b] for a, b in rep["precedence"])
    for p in seq[1:]:
        assert rep["removal_directions"][p], p
        assert all(abs(np.linalg.norm(d) - 1) < 1e-9 for d in rep["removal_directions"][p])
    for pair in rep["pairs"]:
        assert pair["dof_removed"] + pair["dof_left"] == 6 and len(pair["free"]) == pair["dof_left"]
    printed = capsys.readouterr().out
    assert f"sequence: {' -> '.join(seq)}" in printed and "Free DOFs driven" in printed


def test_hinge_leaf_is_not_held_to_the_pin_axis_before_the_pin(tmp_path):
    im = import_assembly(str(CAD / "lug_hinge.step"))
    plan = im.plan
    # the leaf goes in across the pin axis (x), the pin along it; in the complete assembly the pin blocks the leaf
    assert abs(plan.removal["leaf"][0]) < 1e-9
    assert abs(abs(plan.removal["pin"][0]) - 1) < 1e-9
    assert plan.blocked_by["leaf"] == ["pin"] and plan.blocked_by["pin"] == []
    # the coaxial bores of leaf and base (no contact) still fix the final pose: base/leaf 1 DOF left, pin 2
    left = {(p.reference, p.moving): p.left for p in im.report.pairs}
    assert left[("base", "leaf")] == 1 and left[("base", "pin")] == 2


def test_base_by_option_and_by_contacts(tmp_path, capsys):
    im = import_assembly(str(CAD / "shaft_rings.step"))
    assert im.plan.base == "shaft" and "most contacts" in im.plan.base_reason
    out = tmp_path / "r.json"
    # with the top ring as the base, the rings go on from the other side: still every part, that base first
    assert run([str(CAD / "shaft_rings.step"), "--base", "ring3", "--report-json", str(out)]) == 0
    rep = json.loads(out.read_text())
    assert rep["sequence"][0] == "ring3" and sorted(rep["sequence"]) == sorted(rep["parts"])
    assert run([str(CAD / "shaft_rings.step"), "--base", "nope", "--report-json", str(out)]) == 2
    assert "--base nope: no such part" in capsys.readouterr().err


def test_a_locked_part_names_its_blockers(tmp_path):
    from etasl_ros_control.cad.analysis.assembly_plan import plan_assembly
    from etasl_ros_control.cad.readers.mate_readers import read_mates
    from etasl_ros_control.exceptions import CadImportError
    asm = read_mates(str(CAD / "lug_hinge.step"))
    # a sweep that finds every other part in the way of every direction: nothing can be planned
    with pytest.raises(CadImportError, match="no straight removal direction") as e:
        plan_assembly(asm, hits=lambda name, r: set(asm.components) - {name})
    assert "'leaf'" in str(e.value) and "by" in str(e.value)


def test_every_dof_driven_pin_ends_where_the_cad_has_it(tmp_path):
    """The pin's axial position and angle are left free by its mates; the task drives them to the CAD pose
    (here 6 mm out along the axis), and the report states the values."""
    path = make_step.make("lug_hinge", tmp_path, pin_out_mm=6.0)
    im = import_assembly(str(path))
    from etasl_ros_control.cad.generation.plan_report import plan_report
    goals = plan_report(im)["goals"]
    assert goals["pin"]["translation x"] == pytest.approx(0.006, abs=1e-9)
    assert goals["pin"]["rotation x"] == pytest.approx(0.0, abs=1e-9)
    res = run_free_assembly(im, str(tmp_path / "task.py"))
    assert res["completed"], res["failed_step"]
    assert res["failed_solves"] == 0
    for k, (lin, ang) in res["mate_errors"].items():      # the geometric check of every mate, not the rows
        assert lin < 1e-4 and ang < 1e-3, k
    T_pin = res["T_base_part"]["pin"]
    assert np.linalg.norm(T_pin[:3, 3] - im.goals["pin"].T_asm_goal[:3, 3]) < 1e-4
    assert T_pin[0, 3] == pytest.approx(0.006, abs=1e-4)


def test_neutral_file_keeps_the_no_contact_bores_and_the_order(tmp_path):
    """--neutral writes the coaxial bores as contact: false; the mate file (no shapes: contacts only) plans the
    same order, the leaf across the pin axis and blocked by the pin."""
    neutral = tmp_path / "lug_hinge.mates.yaml"
    assert run([str(CAD / "lug_hinge.step"), "--neutral", str(neutral)]) == 0
    assert neutral.read_text().count("contact: false") == 2
    im = import_assembly(str(neutral))
    assert im.plan.sequence == ["base", "leaf", "pin"]
    assert abs(im.plan.removal["leaf"][0]) < 1e-9 and im.plan.blocked_by["leaf"] == ["pin"]


@pytest.mark.parametrize("name", ["shaft_rings", "pins_lid", "bracket_cover"])
def test_every_part_placed_by_the_generated_task(tmp_path, name):
    """The generated task, free-floating on the real solver, places every part in the planned order: every
    mate within 1e-4 m / 1e-3 rad by the geometric check of the final poses. The parts placed before the one
    going in stand at their assembled poses in its mates (a ring's mates with the ring below do not pull that
    ring away)."""
    im = import_assembly(str(CAD / f"{name}.step"))
    res = run_free_assembly(im, str(tmp_path / "task.py"))
    assert res["completed"], res["failed_step"]
    assert res["failed_solves"] == 0
    for k, (lin, ang) in res["mate_errors"].items():
        assert lin < 1e-4 and ang < 1e-3, k


def test_generated_task_reference_is_the_planned_base(tmp_path):
    """box_corner.step names no base: the corner (equal contacts, the larger volume) is the task's reference,
    not the first component of the first mate; with --base box the box is."""
    import runpy
    out = tmp_path / "t.py"
    assert run([str(CAD / "box_corner.step"), "-o", str(out)]) == 0
    g = runpy.run_path(str(out), init_globals={"mode": "free"})
    assert g["BASE"] == "corner" and list(g["PARTS"]) == ["box"]
    assert run([str(CAD / "box_corner.step"), "--base", "box", "-o", str(out)]) == 0
    g = runpy.run_path(str(out), init_globals={"mode": "free"})
    assert g["BASE"] == "box" and list(g["PARTS"]) == ["corner"]
