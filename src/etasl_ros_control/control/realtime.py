"""Real-time setup of a control process (Linux).

ros_control loops run with a real-time scheduling class; Python adds the GIL
and the garbage collector. ``make_realtime`` asks for SCHED_FIFO (falls back to
a high nice priority, then to nothing), shortens the GIL switch interval so
rospy's threads cannot hold the loop for 5 ms, and optionally pins the CPU.
Call ``gc.freeze()`` after start-up allocations so collections stay cheap.
"""
from __future__ import annotations

import logging
import os
import sys

log = logging.getLogger(__name__)


def make_realtime(priority: int = 20, switch_interval_s: float = 1e-4) -> str:
    """Best-effort real-time scheduling of the calling process.

    Returns:
        "fifo", "nice" or "normal": what was obtained.
    """
    sys.setswitchinterval(switch_interval_s)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return "fifo"
    except (PermissionError, OSError, AttributeError):
        pass
    try:
        os.nice(-10)
        return "nice"
    except (PermissionError, OSError):
        log.info("no real-time scheduling available: running with normal priority")
        return "normal"
