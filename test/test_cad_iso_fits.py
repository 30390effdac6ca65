"""ISO 286 fit names from modelled diameters, against the thesis's published zones (interfaces.md)."""
from __future__ import annotations

import math

import pytest

from etasl_ros_control.cad.readers.inference import fit_description
from etasl_ros_control.cad.readers.iso_fits import iso_fit_text, iso_fits


def test_thesis_zones_20_H9_d9():
    # interfaces.md "Peg-in-hole tolerances": holes 20 H9 = 20.000..20.052, pegs 20 d9 = 19.883..19.935
    (f,) = iso_fits(20.026, 19.909)
    assert f.designation == "H9/d9" and f.nominal_mm == 20.0 and f.kind == "clearance"
    assert f.hole_limits_mm == pytest.approx((20.000, 20.052))
    assert f.shaft_limits_mm == pytest.approx((19.883, 19.935))
    assert [x.designation for x in iso_fits(20.052, 19.935)] == ["H9/d9"]      # the zone limits are inside
    # 19.883 is also in 20 c11 (19.760..19.890): both names, loosest first
    assert [x.designation for x in iso_fits(20.000, 19.883)] == ["H11/c11", "H9/d9"]
    assert iso_fits(20.053, 19.909) == [] and iso_fits(20.026, 19.936) == []


def test_thesis_loose_pegs_have_no_iso_name():
    # the loose 19.6 mm pegs (clearance 0.400..0.452 mm) are in no preferred zone
    assert iso_fit_text(20.026, 19.6) == "no ISO 286 preferred fit"


def test_one_pair_in_two_zones_names_both_loosest_first():
    assert iso_fit_text(20.0, 19.99) == "ISO 286 H7/g6 or H7/h6 at 20 mm"


def test_interference_and_the_nominal_the_hole_was_drawn_at():
    (f,) = iso_fits(10.0, 10.02)          # 10 p6: +15..+24 um
    assert f.designation == "H7/p6" and f.kind == "interference"
    assert iso_fit_text(10.1, 10.0) == "ISO 286 H11/c11 at 10.1 mm"


@pytest.mark.parametrize("d_hole, d_shaft", [(600.0, 599.9), (math.nan, 10.0), (0.0, 0.0), (-5.0, -5.1)])
def test_out_of_range_sizes_get_no_name(d_hole, d_shaft):
    assert iso_fits(d_hole, d_shaft) == []


def test_the_step_fit_note_carries_the_name():
    assert fit_description(0.010, 0.009995) == \
        "diameter 20.000 / 19.990 mm: clearance 0.010 mm, ISO 286 H7/g6 or H7/h6 at 20 mm"
