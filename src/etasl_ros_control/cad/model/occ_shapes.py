"""Open CASCADE basics every STEP stage shares: a quiet console, a 4x4 pose as an OCC placement (mm).

Used by the STEP reader and writer, the contact inference and the sweep directions. Lengths here are
Open CASCADE's session unit, millimetres: a pose ``T`` is 4x4 with its translation in [mm].
"""
from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["quiet_occ", "trsf", "located"]


def quiet_occ() -> None:
    """Silence Open CASCADE's console messages (the transfer statistics it prints to stdout)."""
    from OCP.Message import Message
    msgr = Message.DefaultMessenger_s()
    printers = msgr.Printers()
    for i in range(printers.Length(), 0, -1):
        msgr.RemovePrinter(printers.Value(i))


def trsf(T: np.ndarray):
    """``gp_Trsf`` of a 4x4 pose ``T`` (rotation, translation [mm])."""
    from OCP.gp import gp_Trsf
    t = gp_Trsf()
    R, p = np.asarray(T, float)[:3, :3], np.asarray(T, float)[:3, 3]
    t.SetValues(*R[0], p[0], *R[1], p[1], *R[2], p[2])
    return t


def located(shape: Any, T: np.ndarray) -> Any:
    """``shape`` moved by the 4x4 pose ``T`` (translation [mm]): the OCC shape at that placement."""
    from OCP.TopLoc import TopLoc_Location
    return shape.Moved(TopLoc_Location(trsf(T)))
