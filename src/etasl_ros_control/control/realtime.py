"""Real-time setup of a control process (Linux).

ros_control loops run with a real-time scheduling class; Python adds the GIL
and the garbage collector. ``make_realtime`` asks for SCHED_FIFO (falls back to
a high nice priority, then to nothing), shortens the GIL switch interval so
rospy's threads cannot hold the loop for 5 ms, and optionally pins the CPU.
Call ``gc.freeze()`` after start-up allocations so collections stay cheap.

Per thread: the control node runs its loop thread SCHED_FIFO at a loop
priority and rospy's other threads (service/topic, and the threads they spawn,
which inherit the policy) at a lower one, so a service reply is not queued
behind the rest of a loaded host; work that burns CPU for long (loading a
controller compiles its task and runs a C compiler) drops to SCHED_OTHER with
:func:`normal_priority`.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
from typing import Iterator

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


def set_thread_fifo(priority: int, tid: int = 0) -> None:
    """SCHED_FIFO ``priority`` for thread ``tid`` (0 = the calling thread); raises OSError if refused."""
    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))


def set_process_fifo(loop_priority: int, other_priority: int) -> str:
    """Calling thread at ``loop_priority``, all other threads at ``other_priority``; "" or the error."""
    try:
        me = threading.get_native_id()
        for name in os.listdir("/proc/self/task"):
            tid = int(name)
            if tid != me and other_priority > 0:
                try:
                    set_thread_fifo(other_priority, tid)
                except ProcessLookupError:
                    pass
        set_thread_fifo(loop_priority)
    except (OSError, AttributeError) as e:
        return str(e)
    return ""


@contextlib.contextmanager
def normal_priority() -> Iterator[None]:
    """Run the block (and processes it starts) under SCHED_OTHER; restore the policy after."""
    try:
        old_policy = os.sched_getscheduler(0)
        old_param = os.sched_getparam(0)
    except (OSError, AttributeError):
        yield
        return
    changed = old_policy != os.SCHED_OTHER
    if changed:
        try:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            changed = False
    try:
        yield
    finally:
        if changed:
            try:
                os.sched_setscheduler(0, old_policy, old_param)
            except OSError:
                pass
