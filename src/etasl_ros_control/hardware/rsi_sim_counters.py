"""The counters and statistics of the simulated KR C4 (:class:`~.rsi_simulator.RsiSimulator`).

:meth:`RobotCounters.counters` (cheap: the counts, the limit violations of the executed motion, the
freeze credit) and :meth:`RobotCounters.stats` (also what the host commanded, what the robot did and
the reply round trips from a bounded histogram). A part of ``RsiSimulator`` (its state lives there).
Units: SI in the stats (rad, rad/s, rad/s^2; round trips in [ms]).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..limits import MotionJudge
from .kuka_rsi.rsi_xml import DEG2RAD

__all__ = ["RobotCounters", "RTT_BIN_S", "RTT_BINS"]

#: reply round-trip histogram: bin width [s] and bins (up to 20 ms; longer ones in the last bin, their max exact)
RTT_BIN_S, RTT_BINS = 1e-6, 20_000


class RobotCounters:
    """The robot's counters and its statistics of a session."""

    def counters(self) -> dict[str, Any]:
        """The counters alone (cheap; safe to call from another thread).

        Besides the counters in ``self.c``: ``limit_violations`` (every position, velocity
        and acceleration limit exceedance of the executed motion, per joint and robot
        cycle; null without ``limits``), ``limit_violations_by_cause`` (``command``: the
        host's replies broke it; ``missing_reply``: the robot executed its own rule for a
        missing or late reply within the cycles the figure spans), ``..._by_joint`` (A1..A6),
        ``..._by_kind``; ``freeze_credit`` (bool), ``freeze_credit_reason`` and ``rt_policies``; ``ipoc``: the
        IPOC of the last datagram sent [ms]; ``executed_speed_deg_s``: the largest executed joint speed
        of the last judged cycle [deg/s] (0 from a new session on; null without ``limits``): the robot's
        own word that it stands still.
        """
        speed = float(np.max(np.abs(self._judge_v))) if self.judge is not None else None
        return dict(self.c, late_or_missing=self.late_or_missing, stopped=self.stopped, ipoc=self.ipoc,
                    executed_speed_deg_s=speed,
                    **self.limit_violation_counts(), freeze_credit=self.freeze_credit,
                    freeze_credit_reason=self.freeze_credit_reason, rt_policies=self.rt_policies)

    def limit_violation_counts(self) -> dict[str, Any]:
        """``limit_violations`` (total), ``..._by_cause``, ``..._by_joint``, ``..._by_kind`` (null without limits)."""
        return self.judge.counts() if self.judge is not None else MotionJudge.none()

    def stats(self) -> dict[str, Any]:
        """Counters and what the host commanded / the robot did (SI units)."""
        return dict(
            self.c, mode=self.mode, ipoc_step=self.ipoc_step, stopped=self.stopped, stop_reason=self.stop_reason,
            paused=self.paused, late_or_missing=self.late_or_missing, ipoc=self.ipoc,
            address=list(self.address),
            start=list(self.start_deg * DEG2RAD), actual=list(self.actual_deg * DEG2RAD),
            max_cmd_velocity=list(self.max_cmd_velocity),
            max_cmd_acceleration=list(self.max_cmd_acceleration),
            max_cmd_acceleration_cycle=self.max_cmd_acceleration_cycle,
            max_robot_velocity=list(self.max_robot_velocity),
            min_position=list(self.min_position_deg * DEG2RAD),
            max_position=list(self.max_position_deg * DEG2RAD),
            max_correction=list(self.max_correction_deg * DEG2RAD),
            trace=list(self.trace) if self.trace is not None else [],
            **self.limit_violation_counts(), freeze_credit=self.freeze_credit,
            freeze_credit_reason=self.freeze_credit_reason, rt_policies=self.rt_policies,
            **self._rtt_stats())

    def _rtt_stats(self) -> dict[str, float]:
        """Round trip state datagram -> matching reply as the robot sees it [ms]."""
        n = self._n_rtt
        if not n:
            return {"rtt_p50_ms": float("nan"), "rtt_p99_ms": float("nan"), "rtt_max_ms": float("nan")}
        cum = np.cumsum(self._rtt_hist)

        def pct(q: float) -> float:      # the bin's centre (never above the exact max) [ms]
            i = int(np.searchsorted(cum, q * n))
            return 1000.0 * min((i + 0.5) * RTT_BIN_S, self._rtt_max)
        return {"rtt_p50_ms": pct(0.5), "rtt_p99_ms": pct(0.99), "rtt_max_ms": 1000.0 * self._rtt_max}
