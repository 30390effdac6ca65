"""KUKA RSI XML value types (ROS-free): robot state datagrams and host replies.

Wire format (interfaces.md, "KUKA RSI"); axis values on the wire are degrees,
everything returned to callers is SI (rad, rad/s):

* ``position`` mode (stock kuka_experimental, ``RSI_ON(#ABSOLUTE)``):
  robot sends ``<Rob TYPE="KUKA"><RIst .../><RSol .../><AIPos A1..A6/>
  <ASPos A1..A6/><Delay D=".."/><IPOC>n</IPOC></Rob>``; the host answers
  ``<Sen Type="ImFree"><AK A1..A6/><IPOC>n</IPOC></Sen>`` where AK is the
  absolute correction [deg] relative to ASPos at RSI start.
* ``velocity`` mode (the thesis's variant, ``RSI_ON(#RELATIVE)``):
  robot sends ``<Rob ...><Pos A1..A6/><Vel A1..A6/><Eff A1..A6/><IPOC>n</IPOC>
  </Rob>``; the host answers ``<Sen Type="ImFree"><VelCmd A1..A6/><IPOC>n
  </IPOC></Sen>`` where VelCmd is this cycle's increment [deg].

The parsers are strict compiled byte regexes (no DOM): this runs every 4 ms.
Both directions live here, so the robot-side simulator uses the same code.
"""
from __future__ import annotations

import math
import re
from typing import Sequence

import numpy as np

from ...exceptions import RsiProtocolError

MODES = ("velocity", "position")
N_AXES = 6
DEG2RAD = math.pi / 180.0
RAD2DEG = 180.0 / math.pi

#: a decimal number as KUKA writes it (no nan/inf, no hex)
_NUM = rb"(-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"


def _axis_element(tag: bytes) -> re.Pattern:
    """``<tag A1="x" ... A6="x"/>`` with the axes in order, strict."""
    attrs = rb"".join(rb"\s+A%d=\"" % (i + 1) + _NUM + rb"\"" for i in range(N_AXES))
    return re.compile(rb"<" + tag + attrs + rb"\s*/>")


_IPOC = re.compile(rb"<IPOC>\s*(\d{1,19})\s*</IPOC>")
_DELAY = re.compile(rb"<Delay\s+D=\"(-?\d{1,19})\"\s*/>")
_ROB_OPEN = re.compile(rb"\s*<Rob(?:\s+[A-Za-z_]+=\"[^\"<>]*\")*\s*>")
_ROB_CLOSE = re.compile(rb"</Rob>\s*\Z")
_SEN_OPEN = re.compile(rb"\s*<Sen\s+Type=\"([^\"<>]*)\"\s*>")
_SEN_CLOSE = re.compile(rb"</Sen>\s*\Z")

_AIPOS = _axis_element(rb"AIPos")
_ASPOS = _axis_element(rb"ASPos")
_POS = _axis_element(rb"Pos")
_VEL = _axis_element(rb"Vel")
_EFF = _axis_element(rb"Eff")
_AK = _axis_element(rb"AK")
_VELCMD = _axis_element(rb"VelCmd")


def check_mode(mode: str) -> str:
    """Return ``mode`` or raise RsiProtocolError naming the valid modes."""
    if mode not in MODES:
        raise RsiProtocolError(f"RSI mode '{mode}' unknown; valid modes: {', '.join(MODES)}")
    return mode


def parse_ipoc(data: bytes) -> int | None:
    """IPOC timestamp of a (possibly malformed) datagram, or None when unreadable."""
    m = _IPOC.search(data)
    if m is None:
        return None
    return int(m.group(1))


def _axes(pattern: re.Pattern, data: bytes, what: str) -> tuple[float, ...]:
    m = pattern.search(data)
    if m is None:
        raise RsiProtocolError(f"RSI datagram has no valid <{what} A1..A6/> element")
    return tuple(map(float, m.groups()))


class RsiState:
    """Parser of robot state datagrams into preallocated arrays (host side).

    Attributes (SI units; joint order A1..A6):
        position: measured axis positions [rad] (AIPos, or Pos in velocity mode).
        setpoint: commanded axis positions of the KRL path [rad] (ASPos; in
            velocity mode a copy of ``position``, the robot sends no ASPos).
        velocity: measured axis velocities [rad/s] (Vel; zeros in position mode).
        effort: Eff values as sent (velocity mode; zeros in position mode).
        delay: the robot's late-packet counter (Delay D, position mode) [-].
        ipoc: IPOC timestamp of the last parsed datagram [ms ticks].
    """

    def __init__(self, mode: str):
        self.mode = check_mode(mode)
        self.position = np.zeros(N_AXES)
        self.setpoint = np.zeros(N_AXES)
        self.velocity = np.zeros(N_AXES)
        self.effort = np.zeros(N_AXES)
        self.delay = 0
        self.ipoc = 0

    def parse(self, data: bytes) -> int:
        """Parse one datagram; on success update the arrays and return IPOC.

        Raises:
            RsiProtocolError: the datagram is not a complete, well-formed state
                datagram of this mode; the arrays then keep their last values.
        """
        if _ROB_OPEN.match(data) is None or _ROB_CLOSE.search(data) is None:
            raise RsiProtocolError("RSI datagram is not a <Rob ...>...</Rob> document")
        m = _IPOC.search(data)
        if m is None:
            raise RsiProtocolError("RSI datagram has no valid <IPOC>")
        ipoc = int(m.group(1))
        if self.mode == "position":
            pos = _axes(_AIPOS, data, "AIPos")
            sp = _axes(_ASPOS, data, "ASPos")
            d = _DELAY.search(data)
            delay = int(d.group(1)) if d is not None else self.delay
            vel = eff = None
        else:
            pos = _axes(_POS, data, "Pos")
            vel = _axes(_VEL, data, "Vel")
            eff = _EFF.search(data)
            eff = tuple(map(float, eff.groups())) if eff is not None else None
            sp = pos
            delay = self.delay
        if not all(map(math.isfinite, pos + sp + (vel or ()) + (eff or ()))):
            raise RsiProtocolError("RSI datagram holds a non-finite axis value")
        p, s = self.position, self.setpoint
        for i in range(N_AXES):
            p[i] = pos[i] * DEG2RAD
            s[i] = sp[i] * DEG2RAD
        if vel is not None:
            v = self.velocity
            for i in range(N_AXES):
                v[i] = vel[i] * DEG2RAD
        if eff is not None:
            self.effort[:] = eff
        self.delay = delay
        self.ipoc = ipoc
        return ipoc


_REPLY_FMT = {
    "position": b'<Sen Type="ImFree"><AK A1="%.6f" A2="%.6f" A3="%.6f" A4="%.6f" A5="%.6f" '
                b'A6="%.6f"/><IPOC>%d</IPOC></Sen>',
    "velocity": b'<Sen Type="ImFree"><VelCmd A1="%.6f" A2="%.6f" A3="%.6f" A4="%.6f" A5="%.6f" '
                b'A6="%.6f"/><IPOC>%d</IPOC></Sen>',
}

#: decimals of the reply values [deg]; the host quantises to this before sending
REPLY_DECIMALS = 6


def format_reply(mode: str, values_deg: Sequence[float], ipoc: int) -> bytes:
    """Host reply: AK (position mode, absolute [deg]) or VelCmd (velocity mode, increment [deg])."""
    return _REPLY_FMT[mode] % (values_deg[0], values_deg[1], values_deg[2], values_deg[3],
                               values_deg[4], values_deg[5], ipoc)


def parse_reply(mode: str, data: bytes) -> tuple[int, tuple[float, ...]]:
    """Robot side: parse a host reply into ``(ipoc, values_deg)``.

    Raises:
        RsiProtocolError: not a well-formed ``<Sen>`` reply of this mode.
    """
    if _SEN_OPEN.match(data) is None or _SEN_CLOSE.search(data) is None:
        raise RsiProtocolError("RSI reply is not a <Sen Type=...>...</Sen> document")
    m = _IPOC.search(data)
    if m is None:
        raise RsiProtocolError("RSI reply has no valid <IPOC>")
    vals = _axes(_AK if mode == "position" else _VELCMD, data, "AK" if mode == "position" else "VelCmd")
    if not all(map(math.isfinite, vals)):
        raise RsiProtocolError("RSI reply holds a non-finite axis value")
    return int(m.group(1)), vals


def _axes_xml(tag: str, deg: Sequence[float], decimals: int = 4) -> str:
    return "<%s %s/>" % (tag, " ".join('A%d="%.*f"' % (i + 1, decimals, v) for i, v in enumerate(deg)))


def format_state(mode: str, ipoc: int, position_deg: Sequence[float], setpoint_deg: Sequence[float],
                 velocity_deg_s: Sequence[float] | None = None, effort: Sequence[float] | None = None,
                 delay: int = 0, cartesian: Sequence[float] = (0.0,) * 6) -> bytes:
    """Robot side: a state datagram as the KR C4 sends it (values in [deg], [deg/s], [mm])."""
    if mode == "position":
        cart = " ".join('%s="%.4f"' % (k, v) for k, v in zip(("X", "Y", "Z", "A", "B", "C"), cartesian))
        body = ('<RIst %s/><RSol %s/>' % (cart, cart) + _axes_xml("AIPos", position_deg)
                + _axes_xml("ASPos", setpoint_deg) + '<Delay D="%d"/>' % delay)
    else:
        vel = velocity_deg_s if velocity_deg_s is not None else (0.0,) * N_AXES
        eff = effort if effort is not None else (0.0,) * N_AXES
        body = _axes_xml("Pos", position_deg) + _axes_xml("Vel", vel) + _axes_xml("Eff", eff)
    return ('<Rob TYPE="KUKA">%s<IPOC>%d</IPOC></Rob>' % (body, ipoc)).encode("ascii")
