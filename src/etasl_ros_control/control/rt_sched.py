"""Per-thread scheduling of the control process (Linux; no-ops where unsupported).

The loop thread runs SCHED_FIFO at ``loop_priority``; every other thread of
the process (rospy's service/topic threads, and the threads they spawn, which
inherit the policy) at ``other_priority`` so a service reply is not queued
behind the rest of a loaded host. Work that may burn CPU for long (loading a
controller compiles its task and runs a C compiler) drops to SCHED_OTHER
with :func:`normal_priority`. (Process-wide set-up: ``control/realtime.py``.)
"""
from __future__ import annotations

import contextlib
import os
import threading
from typing import Iterator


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
