"""Switch latencies of a run, as the run report sees them (its own receipt times, ROS time [s]).

A group switch shows as groups added on ``active_groups``. It is matched with what
asked for it: a *monitor* switch with the ``e_event`` that named an added group
(``+global.<group>``; it may arrive just before or just after the switch), a *sequence*
switch, which no e_event names, with the last sequence state that moves the robot. A match older than its limit (``monitor_limit_s``, ``sequence_limit_s``) is
counted in ``over_limit`` and one with nothing to match in ``unmatched`` (each event or
state explains one switch, the first after it; a switch received before its e_event, which
comes on another connection, waits for it up to the limit and counts with 0 latency): nothing is
dropped, and the latencies of those are not in the percentiles (they say nothing
about the switch itself but that it came very late or unasked).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = ["SwitchLatencies"]

#: sequence states whose activate_cmd moves the robot (their first word, before '_')
SEQUENCE_PREFIXES = ("LIFT", "RETRACT", "PICKUP", "GO", "STOP", "MOVE")


def _group(g: str) -> str:
    return g[7:] if g.startswith("global.") else g


class SwitchLatencies:
    """Collects e_events, sequence states and active-group changes; :meth:`summary` gives the figures [ms].

    Args:
        monitor_limit_s: oldest e_event taken as the cause of a switch [s].
        sequence_limit_s: oldest sequence state taken as the cause [s].
        sequence_prefixes: first word of the sequence states that switch groups.
    """

    def __init__(self, monitor_limit_s: float = 1.0, sequence_limit_s: float = 2.0,
                 sequence_prefixes: Sequence[str] = SEQUENCE_PREFIXES):
        self.monitor_limit_s = float(monitor_limit_s)
        self.sequence_limit_s = float(sequence_limit_s)
        self.prefixes = tuple(sequence_prefixes)
        self.monitor: list[float] = []
        self.sequence: list[float] = []
        self.unmatched = 0
        self.over_limit = 0
        self.over_limit_max_ms: float | None = None
        #: the first unmatched switches: [t [s], added groups] (to see what nobody asked for)
        self.unmatched_log: list[list] = []
        self._prev: set[str] = set()
        self._event: tuple[float, str] | None = None
        self._state: tuple[float, str] | None = None
        #: a switch no e_event has named yet: (t, added groups, the sequence state at the time)
        self._pending: tuple | None = None

    def _unmatched(self, t: float, added) -> None:
        self.unmatched += 1
        if len(self.unmatched_log) < 20:
            self.unmatched_log.append([t, sorted(added)])

    def event(self, t: float, payload: str) -> None:
        p = self._pending
        if p is not None:
            if any(f"+global.{g}" in payload.split() for g in p[1]) and t - p[0] < self.monitor_limit_s:
                # e_event and active_groups of one cycle arrive on two connections in either order:
                # the switch came with its event (as received here: no later than it)
                self._pending = None
                self.monitor.append(max(0.0, (p[0] - t) * 1e3))
                return
            if t - p[0] >= self.monitor_limit_s:
                self._resolve_pending()
            # else: another payload of the same firing (an exit monitor publishes "exit", then its
            # argument): the switch keeps waiting for the event that names it
        self._event = (t, payload)

    def state(self, t: float, name: str) -> None:
        """A sequence state entered at ``t``; only one that switches groups is kept (the overlapped sequence
        leaves MOVE_1 for SCAN_1 as soon as its activate_cmd returns, before active_groups arrives)."""
        if self._moving((t, name)):
            self._state = (t, name)

    def _over(self, ms: float) -> None:
        self.over_limit += 1
        self.over_limit_max_ms = ms if self.over_limit_max_ms is None else max(self.over_limit_max_ms, ms)

    def _moving(self, st) -> bool:
        return st is not None and bool(st[1].split()) and st[1].split()[0].split("_")[0] in self.prefixes

    def _resolve_pending(self) -> None:
        """No e_event named the waiting switch: the sequence state that moved the robot asked for it, or nobody."""
        t, added, st = self._pending
        self._pending = None
        if self._moving(st):
            if self._state is st:
                self._state = None           # used up
            lat = (t - st[0]) * 1e3
            if t - st[0] < self.sequence_limit_s:
                self.sequence.append(lat)
            else:
                self._over(lat)
        else:
            self._unmatched(t, added)

    def groups(self, t: float, active: str) -> None:
        """A new ``active_groups`` message (space-separated names) received at ``t``."""
        cur = {_group(g) for g in active.split() if g != "global"}
        added, self._prev = cur - self._prev, cur
        if not added:
            return
        if self._pending is not None:
            self._resolve_pending()
        ev = self._event
        named = ev is not None and any(f"+global.{g}" in ev[1].split() for g in added)
        # each e_event / sequence state asks for one switch: it is used up by the first it explains
        if named:
            self._event = None
            if t - ev[0] < self.monitor_limit_s:
                self.monitor.append((t - ev[0]) * 1e3)
            else:
                self._over((t - ev[0]) * 1e3)
        else:
            # a monitor's e_event may still be on the way; else the last sequence state that moves asked for it
            self._pending = (t, added, self._state)

    def summary(self) -> dict:
        """``{p50, max, n, unmatched, over_limit, over_limit_max_ms, monitor: {p50, max, n}, sequence: {..},
        unmatched_log}`` [ms]."""
        def s(v):
            return {"p50": float(np.median(v)) if v else None, "max": float(max(v)) if v else None, "n": len(v)}
        if self._pending is not None:        # nothing more will come for it
            self._resolve_pending()
        both = self.monitor + self.sequence
        return {**s(both), "unmatched": self.unmatched, "over_limit": self.over_limit,
                "over_limit_max_ms": self.over_limit_max_ms, "monitor": s(self.monitor),
                "sequence": s(self.sequence), "unmatched_log": [list(e) for e in self.unmatched_log]}
