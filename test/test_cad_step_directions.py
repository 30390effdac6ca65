"""Assembly directions of STEP parts from OCC sweeps: removal flags, the direction used (consistent with the
mates, reported as used), standoffs, blocked paths."""
from __future__ import annotations

import numpy as np
import pytest

from cad_steps import CAD, make_step as ms, write
from etasl_ros_control.cad.analysis.directions import assembly_directions
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.readers.step_import import read_step_mates
from etasl_ros_control.cad.readers.step_reader import read_step
from etasl_ros_control.cad.analysis.sweep_directions import _Sweep, removal_flags, sweep_free
from etasl_ros_control.exceptions import CadImportError


def _flags(notes: list[str], part: str) -> str:
    return next(n for n in notes if n.startswith(f"component '{part}': removal flags"))


@pytest.mark.parametrize("name,part,insertion,flags", [
    ("pegbar", "peg1", [0, 0, -1], "(0, 0, 0, 0, 1, 0)"),
    ("shaft_key_hub", "shaft", [0, 0, -1], "(0, 0, 0, 0, 1, 0)"),     # the key stops the rotation, x, y
    ("box_corner", "box", -np.ones(3) / np.sqrt(3), "(1, 0, 1, 0, 1, 0)"),
    ("plate_two_pins", "plate", [0, 0, -1], "(0, 0, 0, 0, 1, 0)"),
    ("hinge", "door", [0, 0, -1], "(0, 0, 0, 0, 1, 0)"),
    ("ball_socket", "ball", [0, 0, -1], "(0, 0, 0, 0, 1, 0)"),
])
@pytest.mark.slow
def test_directions_of_the_shipped_assemblies(name, part, insertion, flags):
    dirs, notes = assembly_directions(read_mates(CAD / f"{name}.step"))
    d = dirs[part]
    assert np.allclose(d.insertion, insertion) and d.checked and d.source.startswith("OCC sweep")
    assert flags in _flags(notes, part)
    used = next(n for n in notes if n.startswith(f"component '{part}': removal direction"))
    # the note names the direction used, as removal and as insertion
    assert str([round(-float(v), 6) + 0.0 for v in d.insertion]) in used
    assert f"insertion direction {[round(float(v), 6) + 0.0 for v in d.insertion]}" in used


@pytest.mark.slow
def test_standoffs_clear_the_fit():
    dirs, notes = assembly_directions(read_mates(CAD / "pegbar.step"))
    assert all(d.standoff == pytest.approx(0.025) for d in dirs.values())   # 15 mm deep + 0.5 clear + 5 margin
    dirs, _ = assembly_directions(read_mates(CAD / "shaft_key_hub.step"))
    assert dirs["shaft"].standoff >= 0.06                                 # the 60 mm shaft leaves the bore


@pytest.mark.slow
def test_later_parts_are_swept_against_the_placed_ones():
    _, notes = assembly_directions(read_mates(CAD / "pegbar.step"))
    assert "against block, peg1, peg2, peg3, peg4" in _flags(notes, "peg5")


@pytest.mark.slow
def test_a_roof_over_the_corner_makes_the_box_slide_out(tmp_path):
    """The diagonal is blocked by a roof on the walls; the box slides out along a floor axis instead."""
    parts, inst = ms.box_corner()
    roof = ms.box((-20, -20, 120), (200, 200, 130))
    p = write(tmp_path / "roofed.step", "roofed",
              [(s.name, s.shape) for s in parts] + [("roof", roof)],
              [(i.name, i.part, i.T_asm_part) for i in inst] + [("roof", "roof", np.eye(4))])
    asm = read_step_mates(p)
    asm.components["roof"].fixed = True
    dirs, notes = assembly_directions(asm)
    d = dirs["box"]
    assert np.allclose(d.insertion, [-1, 0, 0]) or np.allclose(d.insertion, [0, -1, 0])
    assert "hits 'roof'" in d.source
    assert "(1, 0, 1, 0, 0, 0)" in _flags(notes, "box")


def test_a_given_direction_into_a_part_is_rejected():
    asm = read_mates(CAD / "plate_two_pins.step")
    asm.components["plate"].insertion_direction = np.array([0.0, 0.0, 1.0])   # removal through the base
    with pytest.raises(CadImportError, match="crosses another part \\('base'"):
        assembly_directions(asm)


def test_no_free_direction_is_an_error(tmp_path):
    """A ring around a captive pin (both ends wider than the bore): no removal without a collision."""
    frame = ms.fuse(ms.box((-30, -30, -10), (30, 30, 0)), ms.cyl(4, -1, 30), ms.cyl(8, 30, 34))
    ring = ms.cut(ms.cyl(10, 0, 10), ms.cyl(4.05, -1, 11))
    p = write(tmp_path / "captive.step", "captive", [("frame", frame), ("ring", ring)],
              [("frame", "frame", np.eye(4)), ("ring", "ring", np.eye(4))])
    with pytest.raises(CadImportError, match="'ring': no free removal direction .*hits 'frame'"):
        assembly_directions(read_step_mates(p))


def test_sweep_sees_a_thin_obstacle_that_boxes_would_not():
    """A blind hole: the peg cannot leave downwards; upwards it can; sideways it hits the wall."""
    a = read_step(CAD / "pegbar.step")
    c, b = a.components["peg1"], a.components["block"]
    sw = _Sweep(c.part.shape, c.T_asm_comp, {"block": (b.part.shape, b.T_asm_comp)})
    assert removal_flags(sw) == (0, 0, 0, 0, 1, 0)
    free, hit, first = sweep_free(sw, np.array([0.0, 0.0, 1.0]))
    assert free and hit is None and 15.0 < first < 16.0          # clear of the hole just above the top face
