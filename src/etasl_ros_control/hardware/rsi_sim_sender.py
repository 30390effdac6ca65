"""The state datagrams of the simulated KR C4 (:class:`~.rsi_simulator.RsiSimulator`): formatted, faults
injected, queued and sent.

Fault injection (seeded, per datagram, :class:`Faults`): ``drop_rate``, ``delay_ms``/``delay_rate``,
bursts of ``burst_length`` dropped datagrams every ``burst_period`` cycles, ``duplicate_rate``,
``reorder_rate``, ``garbage_rate``; one-off faults from the robot's own socket with
:meth:`StateSender.inject` (an IPOC jump, a position glitch). A datagram goes out when its send time
comes (a heap ordered by time: delayed and reordered ones after the next cycle's). A part of
``RsiSimulator`` (its state lives there). Units: degrees on the wire; time in s (monotonic).
"""
from __future__ import annotations

import dataclasses
import heapq
import time

from ..exceptions import ConfigError
from .kuka_rsi.rsi_xml import format_state

__all__ = ["Faults", "StateSender"]


@dataclasses.dataclass
class Faults:
    """Network faults injected on the robot's state datagrams (rates are per datagram)."""

    drop_rate: float = 0.0
    delay_ms: float = 0.0
    delay_rate: float = 1.0
    burst_length: int = 0
    burst_period: int = 0
    duplicate_rate: float = 0.0
    reorder_rate: float = 0.0
    garbage_rate: float = 0.0
    seed: int = 0


class StateSender:
    """Format the robot's state datagram, inject the configured faults, queue and send it."""

    def _datagram(self) -> bytes:
        if self.mode == "position":
            return format_state("position", self.ipoc, self.actual_deg, self.start_deg,
                                delay=self.late_or_missing)
        return format_state("velocity", self.ipoc, self.actual_deg, self.actual_deg, self.velocity_deg_s)

    def _garbage(self, data: bytes) -> bytes:
        kind = self._rng.randrange(3)
        if kind == 0:       # a corrupted number, IPOC still readable
            tag = b"AIPos A1=\"" if self.mode == "position" else b"<Pos A1=\""
            i = data.index(tag) + len(tag)
            return data[:i] + b"1.2.3" + data[i:]
        if kind == 1:       # truncated before the IPOC
            return data[: len(data) // 2]
        return bytes(self._rng.randrange(256) for _ in range(self._rng.randrange(1, 200)))

    def _enqueue(self, t: float, data: bytes) -> None:
        self._qn += 1
        heapq.heappush(self._queue, (t, self._qn, data))

    def inject(self, kind: str, value: float) -> None:
        """One-off fault in the next state datagram (from the robot's own socket).

        ``ipoc_jump``: after it, one truncated copy whose IPOC is ``value`` [ms] ahead;
        ``position_jump``: its A1 reads ``value`` [deg] off the robot's true position
        (a glitch of the measurement only). Counted in ``injected``.
        """
        if kind not in ("ipoc_jump", "position_jump"):
            raise ConfigError("inject kind", kind, "ipoc_jump or position_jump")
        self._inject = (kind, float(value))

    def _send_state(self, t0: float) -> None:
        f, rng = self.faults, self._rng
        inject, self._inject = getattr(self, "_inject", None), None
        if inject is not None and inject[0] == "position_jump":
            true = self.actual_deg.copy()
            self.actual_deg[0] += inject[1]
            data = self._datagram()
            self.actual_deg[:] = true
        else:
            data = self._datagram()
        if inject is not None:
            self.c["injected"] = self.c.get("injected", 0) + 1
            if inject[0] == "ipoc_jump":
                jumped = data.replace(b"<IPOC>%d</IPOC>" % self.ipoc, b"<IPOC>%d</IPOC>" % (self.ipoc + int(inject[1])))
                self._enqueue(t0 + 0.0001, jumped[:-len(b"</Rob>")])     # truncated, IPOC readable
        k = self.cycle
        self._state_intact = False
        if f.burst_length > 0 and f.burst_period > 0 and (k % f.burst_period) < f.burst_length \
                and k >= f.burst_period:
            self.c["dropped"] += 1
            return
        if f.drop_rate and rng.random() < f.drop_rate:
            self.c["dropped"] += 1
            return
        intact = True
        if f.garbage_rate and rng.random() < f.garbage_rate:
            data = self._garbage(data)
            self.c["garbage"] += 1
            intact = False
        t = t0
        if f.delay_ms and rng.random() < f.delay_rate:
            t += f.delay_ms / 1000.0
            self.c["delayed"] += 1
            intact = False
        if f.reorder_rate and rng.random() < f.reorder_rate:
            t = t0 + self.period + 0.0002     # after the next cycle's datagram
            self.c["reordered"] += 1
            intact = False
        self._state_intact = intact
        self._enqueue(t, data)
        if f.duplicate_rate and rng.random() < f.duplicate_rate:
            self._enqueue(t + 0.0001, data)
            self.c["duplicated"] += 1

    def _flush(self, now: float) -> None:
        q = self._queue
        while q and q[0][0] <= now:
            _, _, data = heapq.heappop(q)
            try:
                self.sock.sendto(data, self.host)
                self.c["sent"] += 1
            except OSError:
                pass
            if self._sent_at is None:
                self._sent_at = time.monotonic()
