"""RSI XML value types: robot datagrams of both modes, host replies, malformed input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from etasl_ros_control.exceptions import RsiProtocolError
from etasl_ros_control.hardware.kuka_rsi.rsi_xml import (RsiState, check_mode, format_reply, format_state,
                                                          parse_ipoc, parse_reply)

START = (0.0, -90.0, 90.0, 0.0, 90.0, 0.0)

# a datagram as the stock KR C4 configuration sends it (kuka_experimental)
STOCK = (b'<Rob TYPE="KUKA"><RIst X="445.0000" Y="0.0000" Z="890.0000" A="180.0000" B="0.0000" '
         b'C="180.0000"/><RSol X="445.0000" Y="0.0000" Z="890.0000" A="180.0000" B="0.0000" C="180.0000"/>'
         b'<AIPos A1="10.5000" A2="-90.0000" A3="90.0000" A4="0.0000" A5="90.0000" A6="-0.2500"/>'
         b'<ASPos A1="0.0000" A2="-90.0000" A3="90.0000" A4="0.0000" A5="90.0000" A6="0.0000"/>'
         b'<Delay D="3"/><IPOC>4208193440</IPOC></Rob>')

VEL = (b'<Rob TYPE="KUKA"><Pos A1="1.0" A2="-90.0" A3="90.0" A4="0.0" A5="90.0" A6="0.0"/>'
       b'<Vel A1="18.0" A2="0.0" A3="-36.0" A4="0.0" A5="0.0" A6="1e-3"/>'
       b'<Eff A1="0.5" A2="1.5" A3="0.0" A4="0.0" A5="0.0" A6="0.0"/><IPOC>123456</IPOC></Rob>')


def test_position_mode_datagram_is_parsed_to_radians():
    s = RsiState("position")
    assert s.parse(STOCK) == 4208193440
    np.testing.assert_allclose(s.position, np.radians([10.5, -90, 90, 0, 90, -0.25]))
    np.testing.assert_allclose(s.setpoint, np.radians(START))
    assert s.delay == 3 and isinstance(s.ipoc, int)


def test_velocity_mode_datagram_is_parsed_to_si():
    s = RsiState("velocity")
    assert s.parse(VEL) == 123456
    np.testing.assert_allclose(s.position, np.radians([1, -90, 90, 0, 90, 0]))
    np.testing.assert_allclose(s.velocity, np.radians([18, 0, -36, 0, 0, 1e-3]))
    np.testing.assert_allclose(s.effort, [0.5, 1.5, 0, 0, 0, 0])
    np.testing.assert_allclose(s.setpoint, s.position)


def test_parse_accepts_a_memoryview_and_surrounding_whitespace():
    s = RsiState("position")
    assert s.parse(memoryview(bytearray(b"  " + STOCK + b"\r\n"))) == 4208193440


@pytest.mark.parametrize("bad", [
    b"",
    b"garbage",
    STOCK[:-6],                                                 # truncated: no </Rob>
    STOCK.replace(b'A3="90.0000" A4', b'A3="9x0" A4', 1),       # bad number
    STOCK.replace(b'A1="10.5000"', b'A1="nan"'),                # NaN
    STOCK.replace(b'A1="10.5000"', b'A1="inf"'),
    STOCK.replace(b' A6="-0.2500"', b""),                      # five axes
    STOCK.replace(b"<IPOC>4208193440</IPOC>", b""),             # no IPOC
    STOCK.replace(b"<IPOC>4208193440", b"<IPOC>-5"),            # negative IPOC
    STOCK.replace(b"<ASPos", b"<XSPos"),                        # ASPos missing
    STOCK.replace(b"<Rob", b"<Sen"),                            # wrong root
    VEL,                                                        # other mode
    STOCK + b"<Rob>",                                           # trailing junk
])
def test_malformed_position_datagrams_raise_and_keep_last_values(bad):
    s = RsiState("position")
    s.parse(STOCK)
    before = (s.position.copy(), s.setpoint.copy(), s.ipoc, s.delay)
    with pytest.raises(RsiProtocolError):
        s.parse(bad)
    np.testing.assert_array_equal(s.position, before[0])
    np.testing.assert_array_equal(s.setpoint, before[1])
    assert (s.ipoc, s.delay) == before[2:]


@pytest.mark.parametrize("bad", [STOCK, VEL.replace(b"<Vel", b"<Vxl"), VEL.replace(b'A6="1e-3"', b'A6="1e999"')])
def test_malformed_velocity_datagrams_raise(bad):
    with pytest.raises(RsiProtocolError):
        RsiState("velocity").parse(bad)


def test_ipoc_of_a_malformed_datagram_is_readable_when_present():
    assert parse_ipoc(STOCK.replace(b'A1="10.5000"', b'A1="1.2.3"')) == 4208193440
    assert parse_ipoc(STOCK[:100]) is None
    assert parse_ipoc(b"\x00\xff<IPOC>12a</IPOC>") is None


def test_unknown_mode_names_valid_ones():
    with pytest.raises(RsiProtocolError, match="velocity, position"):
        check_mode("torque")


def test_replies_of_both_modes_echo_ipoc():
    ak = format_reply("position", [0.1, -0.2, 0.0, 1e-7, 45.0, -90.0], 4208193440)
    assert ak.startswith(b'<Sen Type="ImFree"><AK A1="0.100000" A2="-0.200000"')
    assert ak.endswith(b"<IPOC>4208193440</IPOC></Sen>")
    vc = format_reply("velocity", [0.001] * 6, 7)
    assert b"<VelCmd " in vc and b"<IPOC>7</IPOC>" in vc
    assert parse_reply("position", ak) == (4208193440, (0.1, -0.2, 0.0, 0.0, 45.0, -90.0))
    with pytest.raises(RsiProtocolError):
        parse_reply("velocity", ak)
    with pytest.raises(RsiProtocolError):
        parse_reply("position", ak[:-3])


@settings(max_examples=60, deadline=None, derandomize=True)
@given(mode=st.sampled_from(["position", "velocity"]), ipoc=st.integers(0, 2**63 - 1),
       deg=st.lists(st.floats(-400, 400, allow_nan=False), min_size=6, max_size=6))
def test_state_round_trip(mode, ipoc, deg):
    s = RsiState(mode)
    data = format_state(mode, ipoc, deg, START, velocity_deg_s=deg, delay=2)
    assert s.parse(data) == ipoc
    np.testing.assert_allclose(s.position, np.radians(deg), atol=math.radians(0.5e-4) + 1e-12)
    if mode == "position":
        np.testing.assert_allclose(s.setpoint, np.radians(START))
        assert s.delay == 2
    else:
        np.testing.assert_allclose(s.velocity, np.radians(deg), atol=math.radians(0.5e-4) + 1e-12)
