"""The Net F/T driver node's loop without ROS: streaming, health, restart and rate limit.

:class:`NetFTDriver` owns a :class:`netft.NetFTClient` and its :class:`netft.RdtHealth`:
:meth:`NetFTDriver.restart_if_requested`, :meth:`NetFTDriver.receive` and
:meth:`NetFTDriver.process` are one pass of the node's loop (the node checks for
shutdown before :meth:`~NetFTDriver.process`, so a shutdown is never counted as a
sensor silence). While waiting for the first record, or silent in error,
the start request is repeated every ``restart_period_s``; records are passed on at most
``rate_hz`` per second (0: every record) and only while the status is ``ok``.
Thread safe for :meth:`request_restart`, :meth:`bias`, :meth:`stats` and :attr:`status`
from service threads. Times are monotonic wall time [s].
"""
from __future__ import annotations

import dataclasses
import threading
from typing import Optional

import numpy as np

from ..exceptions import ConfigError
from .netft import NetFTClient, RdtHealth, RdtRecord

__all__ = ["NetFTDriver", "DriverStep", "RESTART_PERIOD_S"]

RESTART_PERIOD_S = 0.5     # [s] start requests while waiting or silent in error


@dataclasses.dataclass(frozen=True)
class DriverStep:
    """One pass of the loop.

    Attributes:
        event: :meth:`netft.RdtHealth.step`'s ``ok`` / ``error`` / ``recovered``, or ``""``.
        force_N, torque_Nm: the record's wrench in the sensor frame to publish, or None
            (no record, not ok, or within the rate limit).
    """

    event: str
    force_N: Optional[np.ndarray]
    torque_Nm: Optional[np.ndarray]


class NetFTDriver:
    """Streaming and health of one Net F/T sensor.

    Args:
        client: the RDT client (its socket and scaling).
        health: the status rule.
        rate_hz: largest rate of records passed on [Hz]; 0: every record.
        restart_period_s: period of the start requests while waiting or silent in error [s].

    Raises:
        ConfigError: a negative rate or a non-positive restart period.
    """

    def __init__(self, client: NetFTClient, health: RdtHealth, rate_hz: float = 0.0,
                 restart_period_s: float = RESTART_PERIOD_S):
        if not rate_hz >= 0.0:
            raise ConfigError("~rate", rate_hz, "a rate >= 0 Hz (0: every record)")
        if not restart_period_s > 0.0:
            raise ConfigError("restart period", restart_period_s, "> 0 s")
        self.client, self.health = client, health
        self.min_period_s = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self.restart_period_s = float(restart_period_s)
        self.timeout_s = min(client.max_age_s / 4.0, 0.05)    # receive wait: well inside max_age
        self._lock = threading.Lock()
        self._restart_requested = False
        self._last_start = -float("inf")
        self._last_pass = -float("inf")
        self._bad_before = self._status_before = 0

    @property
    def status(self) -> str:
        """``ok``, ``waiting for data`` or ``error: <reason>``."""
        with self._lock:
            return self.health.status

    def start(self, now: float) -> None:
        """Ask the sensor to stream."""
        self.client.start_streaming()
        self._last_start = now

    def request_restart(self) -> None:
        """Explicit restart (service thread): clear the error and restart streaming next pass."""
        with self._lock:
            self._restart_requested = True

    def bias(self) -> tuple[bool, str]:
        """The sensor's bias request; refused unless the status is ``ok``."""
        status = self.status
        if status != "ok":
            return False, f"not biased: {status}"
        ok = self.client.bias()
        return ok, "bias request sent" if ok else "send failed"

    def stats(self) -> dict:
        """JSON-able counters of the client and the health rule."""
        c, h = self.client, self.health
        with self._lock:
            return {"status": h.status, "packets": c.packets, "bad_packets": c.bad_packets, "gaps": c.gaps,
                    "lost": c.lost, "status_errors": c.status_errors, "status_warnings": c.status_warnings,
                    "status_bits": dict(c.status_bit_counts), "last_status": f"0x{c.last_status:08X}",
                    "errors": h.errors, "recoveries": h.recoveries}

    def restart_if_requested(self, now: float) -> bool:
        """Do a requested restart (status back to ``waiting for data``, streaming asked again)."""
        with self._lock:
            restart, self._restart_requested = self._restart_requested, False
            if restart:
                self.health.reset()
        if restart:
            self.start(now)
        return restart

    def receive(self) -> Optional[RdtRecord]:
        """Wait up to ``timeout_s`` for one record."""
        self._bad_before, self._status_before = self.client.bad_packets, self.client.status_errors
        return self.client.receive(self.timeout_s)

    def process(self, rec: Optional[RdtRecord], now: float) -> DriverStep:
        """Apply the health rule to what :meth:`receive` returned; repeat the start request
        when silent and not ok; pass the record on when ok and outside the rate limit."""
        with self._lock:
            event = self.health.step(rec, self.client, self._bad_before, self._status_before)
            ok, status = self.health.ok, self.health.status
        if rec is None and status != "ok" and now - self._last_start >= self.restart_period_s \
                and now - (self.client.last_time or 0.0) >= self.restart_period_s:
            self.start(now)
        if rec is not None and ok and now - self._last_pass >= self.min_period_s:
            self._last_pass = now
            force, torque = self.client.wrench(rec)
            return DriverStep(event, force, torque)
        return DriverStep(event, None, None)
