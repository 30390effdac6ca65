"""IPOC bookkeeping of an :class:`~.link.RsiLink`: is a datagram's IPOC (and position) plausible, how many
robot cycles it spans, and which of our replies the robot did not apply.

The robot's IPOC step per cycle is learned from a session's first two valid datagrams (re-learned when
``IPOC_RELEARN`` off-grid steps fit a finer grid); an IPOC may lead the kernel receive-time interval
by at most ``max_ipoc_lead_cycles`` cycles; a measured joint may not move further than
``position_jump_factor`` x its velocity limit over the IPOC interval plus ``position_jump_tol``. A
part of ``RsiLink`` (its state lives there). Units: rad; IPOC in the robot's ticks.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["IpocClock", "MAX_IPOC_STEP", "IPOC_RELEARN"]

#: largest IPOC advance per cycle seen in the wild (KR C4 IPO mode 4, kuka_experimental's simulator 1,
#: other controllers 12): bounds the lead before a session's step is learned [ticks per cycle]
MAX_IPOC_STEP = 12
#: off-grid IPOC steps consistent with a finer grid that re-learn the robot's step
IPOC_RELEARN = 3


class IpocClock:
    """IPOC and position plausibility, the robot's step per cycle, missed cycles and lost replies."""

    def _ipoc_plausible(self, ipoc: int, ok: bool) -> bool:
        """``ipoc`` (> last) steps by whole cycles of the robot's IPOC step and leads the kernel
        arrival interval by at most ``max_ipoc_lead_cycles`` cycles.

        Before the step is known (the session's second valid datagram teaches it) the
        largest step seen in the wild (``MAX_IPOC_STEP`` per cycle) bounds the lead. A
        step off the learned grid is implausible, but ``IPOC_RELEARN`` off-grid steps whose
        timing fits a finer grid (the first pair of the session lost a datagram) re-learn it.
        """
        step = ipoc - self.last_ipoc
        cycles = (self.udp.rx_time - self._last_rx) / self.period + self.max_ipoc_lead_cycles
        s = self.ipoc_step
        if not s:
            return step <= MAX_IPOC_STEP * cycles
        if step % s == 0:
            return step <= s * cycles
        fine = math.gcd(s, step)
        if ok and step <= fine * cycles:
            self._off_grid += 1
            if self._off_grid >= IPOC_RELEARN:
                self._event("warn", f"the robot's IPOC advances by {fine} per cycle, not {s}: re-learned")
                self.ipoc_step = fine
                self.counters["ipoc_step"] = fine
                self._off_grid = 0
                return True
        return False

    def _learn_step(self, ipoc: int) -> None:
        """The first IPOC step of a session (two valid datagrams in a row) is the robot's step per cycle."""
        if not self.ipoc_step and self.last_ipoc >= 0 and ipoc > self.last_ipoc:
            self.ipoc_step = ipoc - self.last_ipoc
            self.counters["ipoc_step"] = self.ipoc_step
            if self.ipoc_step != self._period_ticks:
                self._event("info", f"the robot's IPOC advances by {self.ipoc_step} per cycle")

    def _cycles(self, ipoc_delta: int) -> int:
        """Robot cycles in an IPOC interval (1 while the step is not known yet)."""
        s = self.ipoc_step
        return max(1, int(round(ipoc_delta / s))) if s else 1

    def _position_plausible(self, ipoc: int) -> bool:
        """The scratch state's positions are reachable from the last taken ones within the IPOC interval."""
        k = self._cycles(ipoc - self._meas_ipoc)
        d, b = self._d, self._b
        np.subtract(self._scratch.position, self.rx.position, out=d)
        np.abs(d, out=d)
        np.multiply(self._jump_per_cycle, k, out=b)
        b += self.position_jump_tol
        return not bool(np.any(d > b))

    def _check_lost_reply(self, ipoc: int) -> None:
        """Position mode: step the integrator back when the robot did not apply our last reply.

        Delay D counts the robot's late/missing replies up to the previous cycle.
        Over the ``n`` cycles since the last valid datagram we answered ``a``;
        if D grew by more than the ``n - a`` we left unanswered, a reply of ours
        was late or lost. The robot then holds the AK before it (HOLDON=1); we
        assume the lost one is the last (a late host) and step back to it.
        """
        rx = self.rx
        n = self._cycles(ipoc - self._base_ipoc) if ipoc > self._base_ipoc else 0
        lost = rx.delay - self._base_delay - (n - self._answered_since_base) - self._assumed_lost
        if lost > 0 and self._answered_since_base:
            self.counters["lost_replies"] += 1
            self.command_position[:] = self._prev_cmd
        self._assumed_lost = 0
        self._base_ipoc = ipoc
        self._base_delay = rx.delay
        self._answered_since_base = 0

    def _step_cycles(self, ipoc: int) -> None:
        k = self._cycles(ipoc - self.last_ipoc) if self.last_ipoc >= 0 else 1
        if k > 1:
            self.counters["missed_cycles"] += k - 1
        self.cycles_since_last = max(k, 1)
        self.last_ipoc = ipoc
        self._last_rx = self.udp.rx_time
