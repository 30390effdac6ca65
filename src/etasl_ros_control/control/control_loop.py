"""The real-time loop: ``wait_for_cycle -> read -> controller_manager.update -> limits -> write``.

ROS-free: time, /clock publishing and diagnostics are injected. One cycle
allocates nothing in steady state (numpy arrays preallocated, stats in a ring
buffer).

Time: with ``sim_time`` the loop owns ROS time: it starts at ``t0`` and
advances one ``period`` per cycle, published through ``publish_clock``; when
the hardware is silent (``wait_for_cycle`` times out after
``silent_timeout`` [s]) sim time follows the monotonic wall clock so ROS
timeouts still fire. Without ``sim_time`` time comes from ``now()``.

A cycle's command *misses its deadline* when ``write`` returns after the
cycle's start plus one period (the robot's next datagram is due then).
"""
from __future__ import annotations

import logging
import math
import time as _time
import traceback
from typing import Callable, Optional

import numpy as np

from .controller_manager import ControllerManager
from .hardware_interface import POSITION_JOINT_INTERFACE, VELOCITY_JOINT_INTERFACE, RobotHW
from ..limits import CommandLimits, JointLimitsArrays, VelocityJointSaturation

log = logging.getLogger(__name__)


class LimitEnforcer:
    """Hardware-side limits applied in place to the command arrays before ``write``.

    * joints not claimed by a running velocity/position controller, and all
      joints while ``hold`` is set, get the next braking step from the
      previous command (``|v| -= amax*dt``, never a jump to 0);
    * a non-finite command is a bad input: that joint gets the same braking
      step instead (``bad_commands``), nothing non-finite reaches the state;
    * position guard: the velocity is kept below what still stops at the
      position limit with ``amax`` (discrete: ``v*dt + v^2/(2*amax) <= d``);
      clamps count in ``guard_events``;
    * VelocityJointSaturation (ros_control's VelocityJointSaturationHandle);
      a change of more than 1e-9 rad/s counts in ``saturation_events``;
    * position-claimed joints: the position command is clamped to the
      position limits and to ``vmax*dt`` per cycle.

    The rules are :class:`limits.CommandLimits` (plain float arithmetic over the joints: six
    joints take about a fifth of the time of the same rules as numpy calls).
    """

    def __init__(self, hw: RobotHW, limits: JointLimitsArrays):
        self.hw = hw
        self.limits = limits
        self.sat = VelocityJointSaturation(limits)
        self.hold = False
        n = len(hw.joint_names)
        self._n = n
        self._free = np.ones(n, dtype=bool)
        self._pos = np.zeros(n, dtype=bool)
        self._free_idx: tuple = tuple(range(n))
        self._pos_idx: tuple = ()
        self._claims_key: tuple = ()
        self._claims_version = None
        amax = limits.max_acceleration
        self.rules = CommandLimits(limits.min_position, limits.max_position, self.sat.vmax,
                                   np.where(np.isfinite(amax), amax, 1e9), self.sat.amax, self.sat.event_tol)
        self._sent = getattr(hw, "last_command_velocity", None) is not None
        self._prev_pos_cmd = hw.position.copy()
        self.saturation_events = 0
        self.guard_events = 0
        self.brake_cycles = 0
        self.bad_commands = 0

    def reset(self) -> None:
        """Forget previous commands (e.g. after an RSI reconnect): prev = 0, positions = measured."""
        self.sat.reset()
        self._prev_pos_cmd[:] = self.hw.position

    def _refresh(self) -> None:
        vel_iface = self.hw.interfaces.get(VELOCITY_JOINT_INTERFACE)
        pos_iface = self.hw.interfaces.get(POSITION_JOINT_INTERFACE)
        vc = vel_iface.claims if vel_iface is not None else {}
        pc = pos_iface.claims if pos_iface is not None else {}
        key = (tuple(vc), tuple(pc))
        if key == self._claims_key:
            return
        self._claims_key = key
        names = self.hw.joint_names
        was_pos = self._pos.copy()
        self._free[:] = True
        self._pos[:] = False
        for j in vc:
            self._free[names.index(j)] = False
        for j in pc:
            i = names.index(j)
            self._free[i] = False
            self._pos[i] = True
        new_pos = self._pos & ~was_pos
        self._prev_pos_cmd[new_pos] = self.hw.position[new_pos]
        self._free_idx = tuple(int(i) for i in np.flatnonzero(self._free))
        self._pos_idx = tuple(int(i) for i in np.flatnonzero(self._pos))

    def enforce(self, dt: float, claims_version: int | None = None) -> None:
        """Limit ``hw.velocity_command`` (and position commands) in place for a cycle of ``dt`` [s].

        ``claims_version``: the manager's ``claims_version``; the claims are only
        re-read when it changed (None: compare them every cycle).
        """
        hw = self.hw
        if claims_version is None or claims_version != self._claims_version:
            self._claims_version = claims_version
            self._refresh()
        cmd = hw.velocity_command
        prev_arr = self.sat.prev
        if self._sent:
            # the driver may have sent its own braking step in a late cycle: saturate from what went out
            prev_arr[:] = hw.last_command_velocity
        cmd_l = cmd.tolist()
        prev_l = prev_arr.tolist()
        rules = self.rules
        if self.hold:
            rules.brake_along_path(prev_l, cmd_l, dt)
            self.brake_cycles += 1
        elif self._free_idx:
            rules.brake_joints(prev_l, cmd_l, self._free_idx, dt)
            self.brake_cycles += 1
        for i in self._pos_idx:
            cmd_l[i] = 0.0
        guard, sat, bad = rules.limit(cmd_l, prev_l, hw.position.tolist(), dt)
        cmd[:] = cmd_l
        prev_arr[:] = cmd_l
        if guard:
            self.guard_events += guard
        if sat:
            self.saturation_events += sat
            self.sat.events += sat
        if bad:
            self.bad_commands += bad
        if self._pos_idx:
            lim = self.limits
            rules.limit_positions(hw.position_command, self._prev_pos_cmd, self._pos, lim.max_velocity,
                                  lim.min_position, lim.max_position, dt)


class CycleStats:
    """Per-cycle compute and latency times [s] as histograms of 1 us bins (up to 50 ms), plus counters.

    Adding a cycle is two bin increments; ``summary()`` reads percentiles off the
    cumulative histograms in tens of microseconds, whatever the number of cycles
    (a percentile over a long sample buffer holds the GIL for milliseconds, and
    the loop thread would wait for it). Percentiles are exact to the bin width
    (the upper edge of the bin is reported); the maxima are exact.
    """

    BIN_S = 1e-6

    def __init__(self, max_s: float = 0.05):
        self.nbins = int(round(max_s / self.BIN_S)) + 1
        self.hist_compute = np.zeros(self.nbins, dtype=np.int64)
        self.hist_latency = np.zeros(self.nbins, dtype=np.int64)
        self._last = self.nbins - 1
        self.n = 0
        self.missed = 0
        self.silent = 0
        self.max_compute = 0.0
        self.max_latency = 0.0

    def clear(self) -> None:
        """Back to no cycles, in place: no allocation (a fresh 800 kB of histograms, faulted in
        under the GIL on a VM, held the loop thread past its deadline)."""
        self.hist_compute.fill(0)
        self.hist_latency.fill(0)
        self.n = self.missed = self.silent = 0
        self.max_compute = self.max_latency = 0.0

    def add(self, compute: float, latency: float, missed: bool) -> None:
        """``compute``: read..write [s]; ``latency``: cycle start (datagram) .. write done [s]."""
        i = int(compute * 1e6)
        self.hist_compute[i if 0 <= i < self._last else (self._last if i > 0 else 0)] += 1
        j = int(latency * 1e6)
        self.hist_latency[j if 0 <= j < self._last else (self._last if j > 0 else 0)] += 1
        self.n += 1
        if missed:
            self.missed += 1
        if compute > self.max_compute:
            self.max_compute = compute
        if latency > self.max_latency:
            self.max_latency = latency

    def _pct(self, hist: np.ndarray, q: float, cum: np.ndarray | None = None) -> float:
        """Upper edge of the bin holding the ``q`` percentile [ms]."""
        cum = np.cumsum(hist) if cum is None else cum
        k = int(np.searchsorted(cum, q / 100.0 * cum[-1], side="left"))
        return (k + 1) * self.BIN_S * 1e3

    def summary(self) -> dict:
        summary = {"cycles": self.n, "missed_cycles": self.missed, "silent_timeouts": self.silent}
        if self.n:
            cc = np.cumsum(self.hist_compute)
            cl = np.cumsum(self.hist_latency)
            summary.update(compute_p50_ms=self._pct(self.hist_compute, 50, cc),
                           compute_p99_ms=self._pct(self.hist_compute, 99, cc),
                           compute_max_ms=float(self.max_compute * 1e3),
                           latency_p50_ms=self._pct(self.hist_latency, 50, cl),
                           latency_p99_ms=self._pct(self.hist_latency, 99, cl),
                           latency_max_ms=float(self.max_latency * 1e3), stats_window=self.n,
                           stats_resolution_ms=self.BIN_S * 1e3)
        return summary


class ControlLoop:
    """Runs the cycle; ``run`` until ``should_stop()`` or ``max_cycles``.

    Hardware faults: when the hardware reports a fault (``hw.fault``, e.g. no RSI
    datagram for the timeout) every running controller aborts with
    ``hardware: <fault>`` (their ``e_event`` says ``error: hardware: <fault>``)
    and stays aborted, every other loaded controller is told ``hardware: lost: <fault>``
    (already stopped or aborted, e.g. by a stale input: it is not aborted again, but its
    ``e_event`` names the loss); when the hardware reconnects (by itself with
    ``auto_reconnect``, or after ``request_hw_restart()``) every controller is
    told ``hardware: reconnected`` and the controllers wait to be started again.
    Logging goes through ``outbox`` (never from inside the cycle), which is woken
    once per cycle after the reply is written.

    Args:
        hw: robot (already ``init``-ed, or connecting: the loop waits for it).
        cm: controller manager of ``hw``.
        limits: joint limits of all hardware joints.
        sim_time: the loop owns ROS time (free-running runs).
        now: ROS time source [s] when not ``sim_time`` (wall time: ``time.time``).
        publish_clock: called with the sim time [s] every cycle (sim_time only).
        t0: initial sim time [s].
        silent_timeout: [s] wait for the hardware before the wall-clock fallback.
        outbox: where logging (and the controllers' ROS work) goes; None: log at once.
        phase_stats: also time read / update / limits / write separately (``report()["phases"]``:
            p50/p99 per phase [ms]; costs four clock reads per cycle).
    """

    def __init__(self, hw: RobotHW, cm: ControllerManager, limits: JointLimitsArrays,
                 sim_time: bool = True, now: Optional[Callable[[], float]] = None,
                 publish_clock: Optional[Callable[[float], None]] = None, t0: float = 0.0,
                 silent_timeout: float = 0.1, outbox=None, phase_stats: bool = False):
        self.hw = hw
        self.cm = cm
        self.period = float(hw.period)
        self.enforcer = LimitEnforcer(hw, limits)
        self.stats = CycleStats()
        self._spare_stats = CycleStats()     # reset_stats() clears this one and swaps it in
        self.sim_time = sim_time
        self.now = now or _time.monotonic
        self.publish_clock = publish_clock
        self.time = t0
        self.silent_timeout = silent_timeout
        self.outbox = outbox
        self.on_cycle: Optional[Callable[[float], None]] = None  # hook after write (bench/tests)
        #: the hardware fault the controllers were aborted for ("" none)
        self.hw_fault = ""
        self.hw_losses = 0
        self.hw_recoveries = 0
        #: True once the hardware delivered a cycle (RSI: the robot's first valid datagram)
        self.hw_ready = False
        self._restart_hw = False
        self._last_connection = getattr(hw, "connection_id", 0)
        self._has_fault = hasattr(type(hw), "fault") or hasattr(hw, "fault")
        #: per-phase histograms (read, update, limits, write) when ``phase_stats``
        self.phases = {k: CycleStats() for k in ("read", "update", "limits", "write")} if phase_stats else None

    @property
    def hold(self) -> bool:
        return self.enforcer.hold

    @hold.setter
    def hold(self, value: bool) -> None:
        self.enforcer.hold = bool(value)

    def request_hw_restart(self) -> None:
        """Have the loop thread call ``hw.restart()`` before its next wait (any thread may call this)."""
        self._restart_hw = True

    def _post(self, fn: Callable, *args) -> None:
        if self.outbox is None:
            fn(*args)
        else:
            self.outbox.post(fn, *args)

    def _on_hw_fault(self, fault: str) -> None:
        first = not self.hw_fault
        self.hw_fault = fault
        if not first:
            self._post(log.error, "hardware: %s", fault)
            return
        self.hw_losses += 1
        names = self.cm.abort_running(self.time, "hardware: " + fault)
        # the controllers it did not abort (stopped, or aborted before by a fault of their own) hear of it too:
        # each one's e_event names why it cannot run, as it names the reconnect
        self.cm.notify_hardware(self.time, "hardware: lost: " + fault, skip=names)
        self._post(log.error, "hardware: %s; aborted: %s (they stay stopped until restarted: "
                              "switch_controller or ~resume)", fault, ", ".join(names) or "none running")

    def _on_hw_reconnected(self) -> None:
        was = self.hw_fault
        self.hw_fault = ""
        if was:
            self.hw_recoveries += 1
        self.cm.notify_hardware(self.time, "hardware: reconnected")
        self._post(log.warning, "hardware: reconnected%s; stopped controllers stay stopped until restarted",
                   f" after '{was}'" if was else " (new session)")

    def step(self) -> bool:
        """One cycle; False when the hardware was silent (no control cycle ran)."""
        hw = self.hw
        if self._restart_hw:
            self._restart_hw = False
            try:
                hw.restart()
            except Exception:  # noqa: BLE001 - nothing leaves the loop
                self._post(log.error, "hardware restart raised: %s", traceback.format_exc())
        wait_start = _time.monotonic()
        try:
            ok = hw.wait_for_cycle(self.silent_timeout)
        except Exception:  # noqa: BLE001 - nothing leaves the loop
            self._post(log.error, "wait_for_cycle raised: %s", traceback.format_exc())
            ok = False
        if self._has_fault:
            fault = hw.fault
            if fault and fault != self.hw_fault:
                self._on_hw_fault(fault)
        if not ok:
            self._silent_cycle(wait_start)
            return False
        self.hw_ready = True
        start = self._cycle_start()
        compute_start = _time.monotonic()
        dt = self.period
        t = self._advance_time(compute_start - start)
        try:
            if getattr(hw, "reconnected", False):
                conn = getattr(hw, "connection_id", 0)
                if conn > 1 or self.hw_fault:
                    self._on_hw_reconnected()
                self._last_connection = conn
            if self.phases is None:
                self._cycle(t, dt)
            else:
                self._timed_cycle(t, dt)
        except Exception:  # noqa: BLE001 - nothing leaves the loop
            self._post(log.error, "control cycle raised: %s", traceback.format_exc())
        end = _time.monotonic()
        self.stats.add(end - compute_start, end - start, end > start + dt)
        if self.outbox is not None:
            self.outbox.wake()
        if self.on_cycle is not None:
            self.on_cycle(t)
        return True

    def _silent_cycle(self, wait_start: float) -> None:
        """No cycle from the hardware: sim time follows the wall clock (ROS timeouts still fire)."""
        self.stats.silent += 1
        if self.sim_time:
            self.time += max(_time.monotonic() - wait_start, self.period)
            if self.publish_clock is not None:
                self.publish_clock(self.time)
        if self.outbox is not None:
            self.outbox.wake()

    def _advance_time(self, delay_s: float) -> float:
        """The cycle's ROS time [s]; ``delay_s``: how long after its start this thread got to it."""
        if self.sim_time:
            self.time += self.period
            if self.publish_clock is not None:
                self.publish_clock(self.time)
            return self.time
        # the cycle's time is when its measurement came (datagram receipt), not when this
        # thread got to it: stamps of cycles a late loop skipped keep their gaps
        t = self.now() - max(0.0, delay_s)
        if t < self.time:
            t = self.time
        self.time = t
        return t

    def _cycle(self, t: float, dt: float) -> None:
        """read -> controllers -> limits -> write."""
        hw, cm = self.hw, self.cm
        hw.read(t, dt)
        cm.update(t, dt)
        if cm.running_claims_changed():
            cm.refresh_claims()
        self.enforcer.enforce(dt, cm.claims_version)
        hw.write(t, dt)

    def _timed_cycle(self, t: float, dt: float) -> None:
        """:meth:`_cycle` with each phase timed into ``phases``."""
        hw, cm, phases, mono = self.hw, self.cm, self.phases, _time.monotonic
        t_read = mono()
        hw.read(t, dt)
        t_update = mono()
        cm.update(t, dt)
        if cm.running_claims_changed():
            cm.refresh_claims()
        t_limits = mono()
        self.enforcer.enforce(dt, cm.claims_version)
        t_write = mono()
        hw.write(t, dt)
        t_done = mono()
        phases["read"].add(t_update - t_read, 0.0, False)
        phases["update"].add(t_limits - t_update, 0.0, False)
        phases["limits"].add(t_write - t_limits, 0.0, False)
        phases["write"].add(t_done - t_write, 0.0, False)

    def _cycle_start(self) -> float:
        """Monotonic time the cycle began: the hardware's (integrator deadline, RSI datagram receipt)."""
        hw = self.hw
        t = getattr(hw, "cycle_start", None)
        return t if t else _time.monotonic()

    def run(self, should_stop: Callable[[], bool] = lambda: False, max_cycles: Optional[int] = None) -> None:
        n = 0
        while not should_stop():
            if self.step():
                n += 1
                if max_cycles is not None and n >= max_cycles:
                    return

    def reset_stats(self) -> None:
        """Restart the cycle statistics (e.g. after warm-up); safe while the loop runs.

        The spare statistics are cleared in place and swapped in with one assignment; the loop
        may add one more cycle to the set it just dropped, which the next reset clears.
        """
        spare = self._spare_stats
        spare.clear()
        self._spare_stats, self.stats = self.stats, spare
        if self.phases is not None:
            for st in self.phases.values():
                st.clear()

    def report(self) -> dict:
        """JSON-able run summary (diagnostics and the run report)."""
        summary = self.stats.summary()
        summary.update(saturation_events=self.enforcer.saturation_events, guard_events=self.enforcer.guard_events,
                       bad_commands=self.enforcer.bad_commands,
                       hold=self.hold, max_abs_velocity=float(np.abs(self.hw.velocity).max(initial=0.0)),
                       controllers={c.name: c.state for c in self.cm.controllers},
                       hw_counters=dict(self.hw.counters),
                       controller_stats={c.name: dict(c.stats) for c in self.cm.controllers
                                         if isinstance(getattr(c, "stats", None), dict)},
                       hw_ready=self.hw_ready, hw_fault=self.hw_fault, hw_losses=self.hw_losses,
                       hw_recoveries=self.hw_recoveries)
        if hasattr(self.hw, "status"):
            summary["hw_status"] = str(self.hw.status)
        if hasattr(self.hw, "late_log"):
            summary["hw_late_log"] = [list(e) for e in self.hw.late_log]
        if self.outbox is not None:
            summary["outbox"] = self.outbox.stats()
        if self.phases is not None:
            summary["phases"] = {k: {"p50_ms": phase.get("compute_p50_ms"), "p99_ms": phase.get("compute_p99_ms"),
                                     "max_ms": phase.get("compute_max_ms")}
                                 for k, phase in ((k, st.summary()) for k, st in self.phases.items())}
        return summary
