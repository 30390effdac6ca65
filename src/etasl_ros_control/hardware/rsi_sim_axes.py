"""What the simulated KR C4 (:class:`~.rsi_simulator.RsiSimulator`) does with a host's reply, like RSI's
AXISCORR object: the correction applied, clamped and monitored, the software limit switches, the servo.

* ``position`` mode (#ABSOLUTE, HOLDON=1): target = start + AK; a missing reply keeps the last AK.
* ``velocity`` mode (#RELATIVE, HOLDON=0): target += VelCmd; a missing reply adds nothing.

The correction is clamped to the window (AXISCORR) and one outside it stops RSI (AXISCORRMON), as does
a target outside the joint limits; ``max_late`` late or missing replies stop RSI. It records what the
host commanded (velocity, acceleration per reply) and judges the executed motion against the limits
(:meth:`AxisCorrection._judge`). A part of ``RsiSimulator`` (its state lives there). Units: degrees
on the wire and in ``*_deg``; the recorded maxima in SI.
"""
from __future__ import annotations

import math

import numpy as np

from .kuka_rsi.rsi_xml import DEG2RAD

__all__ = ["AxisCorrection"]


class AxisCorrection:
    """Apply one cycle's reply (or its absence) to the axes; stop RSI on a monitored fault."""

    def _stop(self, reason: str) -> None:
        if not self.stopped:
            self.stopped = True
            self.stop_reason = reason

    def _apply(self, reply: tuple[float, ...] | None) -> None:
        dt = self.period
        if self.trace is not None:
            self.trace.append((self.ipoc, None if reply is None else list(reply)))
        if self._state_intact and self._cycle_wall_late:
            # late by the wall clock: credited (the simulator was itself frozen in this cycle) or not
            self.c["late_wall_clock"] += 1
            if self._cycle_credit > 0.0:
                self.c["freeze_credited_cycles"] += 1
            else:
                self.c["host_late_not_explained_by_freeze"] += 1
        self._missing_hist = ((self._missing_hist << 1) | (reply is None)) & 0b111
        if reply is None:
            self.c["missing_replies"] += 1
            if self._state_intact:      # not an injected network fault: the host's
                self.c["host_missed"] += 1
            self.late_or_missing += 1
            if self.late_or_missing >= self.max_late:
                self._stop(f"RSI stopped: {self.late_or_missing} late or missing replies")
            new_corr = self.correction_deg.copy()          # position: HOLDON=1; velocity: +0
        else:
            self.c["replies_ok"] += 1
            vals = np.array(reply, dtype=float)
            if self.mode == "position":
                new_corr = vals
                step = vals - (self._last_ak if self._last_ak is not None else self.correction_deg)
                self._last_ak = vals
            else:
                new_corr = self.correction_deg + vals
                step = vals
            v = step * DEG2RAD / dt
            np.maximum(self.max_cmd_velocity, np.abs(v), out=self.max_cmd_velocity)
            # acceleration only between replies of consecutive cycles: across a missed
            # cycle the robot itself stopped (velocity mode) or held (position mode)
            if self._last_cmd_v is not None and self._last_reply_cycle == self.c["cycles"] - 1:
                acc = np.abs(v - self._last_cmd_v) / dt
                if np.any(acc > self.max_cmd_acceleration):
                    self.max_cmd_acceleration_cycle = self.c["cycles"]
                np.maximum(self.max_cmd_acceleration, acc, out=self.max_cmd_acceleration)
            self._last_reply_cycle = self.c["cycles"]
            self._last_cmd_v = v
        lim = self.correction_limit
        over = np.abs(new_corr) > lim + 1e-9
        if over.any():
            i = int(np.argmax(over))
            self._stop(f"AXISCORRMON: A{i + 1} correction {new_corr[i]:.3f} deg outside +-{lim:g} deg")
            new_corr = np.clip(new_corr, -lim, lim)        # AXISCORR clamps
        target = self.start_deg + new_corr
        bad = (target < self.min_deg) | (target > self.max_deg)
        if bad.any():
            i = int(np.argmax(bad))
            if self.judge is not None and not self.stopped:   # commanded beyond the limits, refused
                self.judge.position(target, 1 if self._missing_hist & self._window_v else 0)
            self._stop(f"software limit switch A{i + 1}: {target[i]:.3f} deg outside "
                       f"[{self.min_deg[i]:g}, {self.max_deg[i]:g}]")
            return
        if self.stopped:
            return
        self.correction_deg = new_corr
        self.target_deg = target
        prev = self.actual_deg.copy()
        if self.servo_tau > 0:
            self.actual_deg += (target - self.actual_deg) * (1.0 - math.exp(-dt / self.servo_tau))
        else:
            self.actual_deg[:] = target
        self.velocity_deg_s = (self.actual_deg - prev) / dt
        np.maximum(self.max_robot_velocity, np.abs(self.velocity_deg_s) * DEG2RAD, out=self.max_robot_velocity)
        np.minimum(self.min_position_deg, self.actual_deg, out=self.min_position_deg)
        np.maximum(self.max_position_deg, self.actual_deg, out=self.max_position_deg)
        np.maximum(self.max_correction_deg, np.abs(self.correction_deg), out=self.max_correction_deg)
        if self.judge is not None:
            self._judge()

    @property
    def _window_v(self) -> int:
        """Cycles (bit mask, bit 0 = this one) whose replies the executed velocity depends on:
        velocity mode this reply's increment; position mode this AK and the one before."""
        return 0b1 if self.mode == "velocity" else 0b11

    def _judge(self) -> None:
        """Count the limits the motion of this cycle broke (robot side, ``limit_violations*``).

        The executed position, its change per cycle (velocity) and the change of that
        (acceleration) against the limits, with the wire format's rounding as tolerance
        (``tolerance_deg``). Cause ``missing_reply`` when a reply the figure depends on
        was missing or late (the robot then held or added nothing itself), else ``command``.
        """
        wv = self._window_v
        cause_v = 1 if self._missing_hist & wv else 0
        cause_a = 1 if self._missing_hist & ((wv << 1) | 1) else 0
        p, v = self.actual_deg, self._judge_v
        np.subtract(p, self._judge_p, out=v)
        v /= self.period
        self.judge.step(p, v, cause_v, cause_a)
        self._judge_p[:] = p
