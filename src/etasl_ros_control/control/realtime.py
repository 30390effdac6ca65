"""Real-time setup of a control process (Linux).

ros_control loops run with a real-time scheduling class; Python adds the GIL
and the garbage collector. ``make_realtime`` asks for SCHED_FIFO (falls back to
a high nice priority, then to nothing), shortens the GIL switch interval so
rospy's threads cannot hold the loop for 5 ms, and optionally pins the CPU.
Call ``gc.freeze()`` after start-up allocations so collections stay cheap, and
``lock_memory()`` so the loop's pages are never paged out.

Per thread: the control node runs its loop thread SCHED_FIFO at a loop
priority and rospy's other threads (service/topic, and the threads they spawn,
which inherit the policy) at a lower one, so a service reply is not queued
behind the rest of a loaded host; work that burns CPU for long (loading a
controller compiles its task and runs a C compiler) drops to SCHED_OTHER with
:func:`normal_priority`.
"""
from __future__ import annotations

import contextlib
import gc
import logging
import os
import sys
import threading
from time import perf_counter as _perf_counter
from typing import Iterator

from ..exceptions import ConfigError

log = logging.getLogger(__name__)


def tune_interpreter(switch_interval_s: float = 5e-4, freeze_gc: bool = True) -> None:
    """Shorten the GIL switch interval [s] and move start-up objects out of the GC's reach.

    Call again (``freeze_gc=True``) after the rest of the process is built, so
    its objects are frozen too; the collector then only scans per-cycle garbage.
    """
    sys.setswitchinterval(switch_interval_s)
    if freeze_gc:
        gc.collect()
        gc.freeze()


def make_realtime(priority: int = 20, switch_interval_s: float = 1e-4) -> str:
    """Best-effort real-time scheduling of the calling process.

    Returns:
        "fifo", "nice" or "normal": what was obtained.
    """
    tune_interpreter(switch_interval_s, freeze_gc=False)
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


_POLICY_NAMES = {getattr(os, n): n for n in ("SCHED_OTHER", "SCHED_FIFO", "SCHED_RR", "SCHED_BATCH", "SCHED_IDLE")
                 if hasattr(os, n)}


def read_policy(tid: int = 0) -> dict:
    """Scheduling policy and priority of thread/process ``tid`` (0 = the caller) as the kernel reports it.

    Read back with ``os.sched_getscheduler``/``sched_getparam``, never assumed
    from the request: ``{"policy": "SCHED_FIFO", "priority": 60}``, or
    ``{"policy": None, "priority": None, "error": "..."}`` when it cannot be read.
    """
    try:
        pol = os.sched_getscheduler(tid)
        prio = os.sched_getparam(tid).sched_priority
    except (OSError, AttributeError) as e:
        return {"policy": None, "priority": None, "error": str(e)}
    return {"policy": _POLICY_NAMES.get(pol, str(pol)), "priority": int(prio)}


def set_thread_fifo(priority: int, tid: int = 0) -> None:
    """SCHED_FIFO ``priority`` for thread ``tid`` (0 = the calling thread); raises OSError if refused."""
    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))


def policy_entry(tid: int, requested: int) -> dict:
    """Thread ``tid``'s policy as read back (:func:`read_policy`), what was requested (SCHED_FIFO
    ``requested``; 0: SCHED_OTHER) and ``ok``: whether it holds (always for SCHED_OTHER)."""
    got = read_policy(tid)
    ok = (got["policy"] == "SCHED_FIFO" and got["priority"] == requested) if requested > 0 else True
    return dict(got, requested=f"SCHED_FIFO {requested}" if requested > 0 else "SCHED_OTHER", ok=ok)


def fifo_for_process(priority: int, worker_tid: int | None, all_threads: bool = True) -> tuple[dict, list[str]]:
    """SCHED_FIFO for every thread of this process: the calling thread (a control loop) ``priority`` (> 0),
    the thread ``worker_tid`` (its outbox worker) ``priority - 5``, every other ``priority - 10`` (at
    least 1; ``all_threads`` false: only the caller).

    Returns:
        (policies, refusals): :func:`policy_entry` of ``control_loop``, ``outbox`` (with a worker) and
        ``ros_threads`` (the others, ``threads``: how many, ``ok`` when all hold); a text per refused thread.
    """
    me = threading.get_native_id()
    others = max(1, priority - 10) if all_threads else 0
    w_prio = max(1, priority - 5) if all_threads else 0
    errors, rest = [], []
    for tid in [int(n) for n in os.listdir("/proc/self/task")]:
        want = priority if tid == me else (w_prio if tid == worker_tid else others)
        if tid not in (me, worker_tid):
            rest.append(tid)
        if want <= 0:
            continue
        try:
            set_thread_fifo(want, 0 if tid == me else tid)
        except ProcessLookupError:      # the thread ended meanwhile: nothing to set or to report
            if tid in rest:
                rest.remove(tid)
        except OSError as e:
            errors.append(f"{tid}: {e}")
    pol = {"control_loop": policy_entry(0, priority)}
    if worker_tid is not None:
        pol["outbox"] = policy_entry(worker_tid, w_prio)
    entries = [policy_entry(t, others) for t in rest]
    if entries:
        pol["ros_threads"] = dict(entries[0], ok=all(e["ok"] for e in entries), threads=len(entries))
    return pol, errors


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


def parse_cpu(spec) -> int:
    """A CPU index from a parameter: an int (-1 = no pinning) or ``"last"`` (the highest CPU allowed).

    Raises:
        ValueError: anything else, or a CPU this process may not use.
    """
    if spec is None or spec == "" or spec == -1 or spec == "-1":
        return -1
    allowed = sorted(os.sched_getaffinity(0))
    if spec == "last":
        return allowed[-1]
    try:
        cpu = int(spec)
    except (TypeError, ValueError):
        raise ConfigError("cpu", spec, "an integer, -1 or 'last'") from None
    if cpu not in allowed:
        raise ConfigError("cpu", cpu, f"one this process may use ({allowed})")
    return cpu


def pin_thread_to_cpu(cpu: int) -> str:
    """Pin the calling thread to ``cpu`` (-1: leave it); "" or the error."""
    if cpu < 0:
        return ""
    try:
        os.sched_setaffinity(0, {cpu})     # pid 0 = the calling thread on Linux
    except (OSError, AttributeError) as e:
        return str(e)
    return ""


def keep_process_off_cpu(cpu: int) -> str:
    """Every thread of this process (and the ones they start later) off ``cpu``; "" or the error.

    Why: the RSI I/O child spins at a higher SCHED_FIFO priority on its CPU while it waits for
    the loop's command. A thread of the control process woken onto that CPU (the scheduler puts
    a woken real-time thread on the CPU with the lowest-priority task, which under load is that
    one) cannot run there; if it holds the GIL, the loop cannot run either until the child gives up.
    """
    allowed = set(os.sched_getaffinity(0))
    if cpu < 0 or cpu not in allowed or len(allowed) < 2:
        return ""
    rest = allowed - {cpu}
    try:
        for name in os.listdir("/proc/self/task"):
            try:
                os.sched_setaffinity(int(name), rest)    # per thread on Linux
            except ProcessLookupError:
                pass
    except OSError as e:
        return str(e)
    return ""


_MCL_CURRENT, _MCL_FUTURE, _MCL_ONFAULT = 1, 2, 4


def lock_memory() -> str:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``, then ``MCL_ONFAULT`` for what is mapped later: keep
    this process's pages resident; "" or the error.

    Why: a real-time loop must not take a major page fault. Linux may page
    out idle file-backed pages (code of rarely run paths, shared libraries)
    even without memory pressure, e.g. a DAMON ``pageout`` scheme (this VM
    runs one for pages idle 60 s); reading them back stalls the loop for
    milliseconds. Needs root or CAP_IPC_LOCK (or a large ``ulimit -l``).
    """
    import ctypes
    import ctypes.util
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            return os.strerror(ctypes.get_errno())
        # then future mappings lock as they are touched instead of being populated at once: with
        # plain MCL_FUTURE every new thread's 8 MB stack is faulted in by pthread_create, which
        # Python calls holding the GIL (a rospy service connection's thread held the loop 3 ms)
        libc.mlockall(_MCL_CURRENT | _MCL_FUTURE | _MCL_ONFAULT)   # Linux >= 4.4; else stays as is
    except (OSError, AttributeError) as e:
        return str(e)
    return ""


class GcPauses:
    """Garbage-collector pauses of this process, any thread (``gc.callbacks``): every collection
    holds the GIL, so a long one in a ROS thread delays the real-time loop as much as its own work.

    ``summary()``: ``{"collections": [gen0, gen1, gen2], "max_ms": longest pause [ms],
    "max_generation": its generation, "max_thread": the thread it ran in, "over_1ms": count}``.
    """

    def __init__(self) -> None:
        self.reset()
        self._t0 = 0.0

    def reset(self) -> None:
        """Forget the pauses so far (e.g. start-up's explicit collections)."""
        self.collections = [0, 0, 0]
        self.max_s = 0.0
        self.max_generation = -1
        self.max_thread = ""
        self.over_1ms = 0

    def install(self) -> "GcPauses":
        gc.callbacks.append(self._callback)
        return self

    def _callback(self, phase: str, info: dict) -> None:
        # no import here: collections also run at interpreter shutdown, when imports fail
        if phase == "start":
            self._t0 = _perf_counter()
            return
        d = _perf_counter() - self._t0
        g = int(info.get("generation", 0))
        self.collections[g] += 1
        if d > 1e-3:
            self.over_1ms += 1
        if d > self.max_s:
            self.max_s, self.max_generation, self.max_thread = d, g, threading.current_thread().name

    def summary(self) -> dict:
        """The pauses since install or the last reset (see the class docstring)."""
        return {"collections": list(self.collections), "max_ms": round(self.max_s * 1e3, 3),
                "max_generation": self.max_generation, "max_thread": self.max_thread, "over_1ms": self.over_1ms}


def realtime_thread(priority: int, cpu: int = -1, lock: bool = True) -> dict[str, str]:
    """The calling thread's real-time setup, each step best effort: SCHED_FIFO ``priority``
    (0: not asked), pinned to ``cpu`` (-1: not), the process's memory locked (``lock``).

    Returns:
        ``{"fifo": err, "pin": err, "lock": err}``: "" where the step was done or not asked.
    """
    errors = {"fifo": "", "pin": pin_thread_to_cpu(cpu), "lock": lock_memory() if lock else ""}
    if priority > 0:
        try:   # real-time priority when allowed (root or CAP_SYS_NICE); reported, fine without
            set_thread_fifo(priority)
        except (OSError, AttributeError) as e:
            errors["fifo"] = str(e)
    return errors
