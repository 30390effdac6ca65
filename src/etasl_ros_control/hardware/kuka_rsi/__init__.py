"""KUKA RSI host driver: XML value types, UDP socket, protocol link (receive path ``link``, sessions
``session``, IPOC bookkeeping ``ipoc_clock``, replies ``reply``), RobotHW."""
from .rsi_hw import KR6_JOINTS, KukaRsiHW
from .rsi_xml import MODES, RsiState, format_reply, format_state, parse_ipoc, parse_reply

__all__ = ["KR6_JOINTS", "KukaRsiHW", "MODES", "RsiState", "format_reply",
           "format_state", "parse_ipoc", "parse_reply"]
