"""Tests of the peg/hole geometry definitions and the contact rule."""
from __future__ import annotations

import math

import numpy as np
import pytest

from etasl_ros_control.devices.peg_geometry import (
    ContactState, InsertionParams, ToleranceBand, contact_rule, depth_error, draw_diameters,
    engaged_length, insertion_depth, insertion_passed, jam_tilt_limit, lateral_error, load_layout,
    make_transform, matrix_to_rpy, radial_clearance, rpy_to_matrix, tilt_angle)
from etasl_ros_control.exceptions import InputError, TaskDefinitionError

P = InsertionParams()  # chamfer 0.5 mm, depth 20 mm, target 15 mm, compliance 0.05 mm
Z = np.array([0.0, 0.0, -1.0])   # hole axis: into the hole (down)
O = np.zeros(3)


def test_rpy_roundtrip():
    rpy = (0.3, -0.7, 2.1)
    assert np.allclose(matrix_to_rpy(rpy_to_matrix(rpy)), rpy)
    R = rpy_to_matrix((0, 0, math.pi / 2))
    assert np.allclose(R @ [1, 0, 0], [0, 1, 0])


def test_depth_and_error():
    assert insertion_depth(np.array([0, 0, -0.012]), O, Z) == pytest.approx(0.012)
    assert insertion_depth(np.array([0, 0, 0.01]), O, Z) == pytest.approx(-0.01)
    assert depth_error(0.0135, 0.015) == pytest.approx(0.0015)


def test_lateral_error_in_entry_plane():
    # Tip in the plane, offset (0.3, 0.4) mm -> 0.5 mm.
    assert lateral_error(np.array([3e-4, 4e-4, 0.0]), Z, O, Z) == pytest.approx(5e-4)
    # Tip above the plane on a tilted axis: measured where the axis pierces the plane.
    z = np.array([math.sin(0.01), 0.0, -math.cos(0.01)])
    tip = np.array([0.0, 0.0, 0.01])
    assert lateral_error(tip, z, O, Z) == pytest.approx(0.01 * math.tan(0.01))
    assert lateral_error(tip, np.array([1.0, 0, 0]), O, Z) == math.inf


def test_clearance_tilt_engaged():
    assert radial_clearance(20.052e-3, 19.6e-3) == pytest.approx(0.226e-3)
    assert tilt_angle(Z, Z) == pytest.approx(0.0, abs=1e-9)
    assert engaged_length(0.3e-3, P.chamfer) == 0.0
    assert engaged_length(5.5e-3, P.chamfer) == pytest.approx(5e-3)
    assert jam_tilt_limit(0.01e-3, 0.05e-3, 0.0) == math.inf
    assert jam_tilt_limit(0.01e-3, 0.05e-3, 6e-3) == pytest.approx(1e-2)


def test_contact_rule_cases():
    c = 0.02e-3
    assert contact_rule(0.0, 0.0, -1e-3, c, P) == ContactState.FREE
    assert contact_rule(0.6e-3, 0.0, 1e-4, c, P) == ContactState.COLLIDED
    assert contact_rule(0.5e-3, 0.0, 1e-4, c, P) == ContactState.SLIDING   # within chamfer + c
    assert contact_rule(0.1e-3, math.radians(1.0), 0.4e-3, c, P) == ContactState.SLIDING  # in the chamfer
    limit = (c + P.compliance_allowance) / 5e-3
    assert contact_rule(0.1e-3, 1.01 * limit, 5.5e-3, c, P) == ContactState.JAMMED
    assert contact_rule(0.1e-3, 0.99 * limit, 5.5e-3, c, P) == ContactState.SLIDING
    assert contact_rule(0.0, 0.0, P.hole_depth, c, P) == ContactState.BOTTOMED
    assert contact_rule(0.0, 0.0, 1e-3, -1e-6, P) == ContactState.COLLIDED  # interference
    with pytest.raises(InputError):
        contact_rule(math.nan, 0.0, 1e-3, c, P)


def test_pass_criterion():
    c = 0.03e-3
    assert insertion_passed("sliding", 0.2e-3, 15.5e-3, c, P)
    assert not insertion_passed("sliding", 0.2e-3, 13.5e-3, c, P)    # depth error 1.5 mm
    assert not insertion_passed("jammed", 0.0, 15e-3, c, P)
    assert not insertion_passed(ContactState.COLLIDED, 0.0, 15e-3, c, P)


def test_diameters_seeded_in_band():
    band = ToleranceBand(19.987e-3, 20.0e-3)
    a, b = draw_diameters(band, 50, seed=7), draw_diameters(band, 50, seed=7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, draw_diameters(band, 50, seed=8))
    assert np.all((a >= band.min_m) & (a <= band.max_m))
    assert np.all(draw_diameters(ToleranceBand(19.6e-3, 19.6e-3), 3, 1) == 19.6e-3)
    with pytest.raises(TaskDefinitionError):
        ToleranceBand(20e-3, 19e-3)


def test_layout_defaults():
    L = load_layout()
    assert L.n_holes == 5
    assert L.insertion.chamfer == pytest.approx(0.5e-3)
    assert L.insertion.hole_depth == pytest.approx(20e-3)
    assert L.bands["h6"].min_m == pytest.approx(19.987e-3)
    assert L.bands["d9"].max_m == pytest.approx(19.935e-3)
    assert L.bands["hole"].max_m == pytest.approx(20.052e-3)
    for i in range(4):
        d = L.T_base_holes[i + 1][:3, 3] - L.T_base_holes[i][:3, 3]
        assert np.linalg.norm(d) == pytest.approx(0.05)
    for T in L.T_base_holes:          # hole z into the hole = down
        assert np.allclose(T[:3, 2], [0, 0, -1], atol=1e-9)
    with pytest.raises(TaskDefinitionError):
        load_layout(overrides={"peg_set": "h7"})
    assert np.allclose(make_transform((1, 2, 3))[:3, 3], (1, 2, 3))
