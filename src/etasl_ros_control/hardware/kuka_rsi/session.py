"""The session state machine of an :class:`~.link.RsiLink`: latch a robot, fault, silence watchdog, restart.

States: ``connecting`` (waiting for the first valid datagram, which latches the start pose and the
robot's address and port), ``running``, ``error`` (``fault`` says why), ``closed``. A silence of
``timeout`` ends the session (the port latch is released, the address kept); a changed ASPos
(position mode) is a new session; persistent malformed datagrams are a fault with the robot still
braked to stand-still. Each (re)latch and fault is recorded in ``events``. A part of ``RsiLink``
(its state lives there). Units: rad inside, degrees on the wire; time in s (monotonic).
"""
from __future__ import annotations

import time

import numpy as np

from ...exceptions import HardwareInterfaceError, RsiProtocolError
from .rsi_xml import RAD2DEG

__all__ = ["RsiSession", "CONNECTING", "RUNNING", "ERROR", "CLOSED"]

CONNECTING, RUNNING, ERROR, CLOSED = "connecting", "running", "error", "closed"


class RsiSession:
    """Connect, latch, fault, end and restart RSI sessions (the states of one link)."""

    def restart(self) -> None:
        """Leave the error state: the next valid datagram (configured filter) latches a new session."""
        if self.state == CLOSED:
            raise HardwareInterfaceError("RSI link is closed")
        self.state = CONNECTING
        self.fault = ""
        self._first = True
        self._consecutive_bad = 0
        self._answer_in_error = False
        self.pending_ipoc = None
        self.udp.unlatch()

    def _event(self, level: str, text: str) -> None:
        self.events.append((time.time(), level, text))

    def _set_fault(self, reason: str, answer: bool = False) -> None:
        """Error state; ``answer``: keep braking the robot to stand-still (same session)."""
        self._answer_in_error = answer
        self.state = ERROR
        self.fault = reason
        self.pending_ipoc = None
        self._event("error", reason)

    def _end_session(self, now: float) -> None:
        """No valid datagram for ``timeout``: the session is over (port latch released)."""
        silence = now - self._last_valid
        self.udp.unlatch_port()
        self._answer_in_error = False
        self.pending_ipoc = None
        if self.state == RUNNING:
            self.counters["timeouts"] += 1
            why = f": {self._rejected_ipoc} datagrams rejected: implausible IPOC" if self._rejected_ipoc else ""
            self._set_fault(f"no RSI datagram for {silence:.2f} s (limit {self.timeout:.2f} s){why}")

    def _latch(self, now: float) -> None:
        """Start pose, integrator, saturation memory, robot address: a new connection."""
        rx = self.rx
        self.start_position[:] = rx.setpoint
        # the integrator starts at the measured position: no jump whether this is a
        # fresh RSI session (AIPos == ASPos) or a restart inside a running one
        self.command_position[:] = rx.position
        self._prev_cmd[:] = rx.position
        self._base_ipoc = rx.ipoc
        self._base_delay = rx.delay
        self._answered_since_base = 0
        self._assumed_lost = 0
        self._last_send_time = 0.0
        self.command_velocity[:] = 0.0
        self.saturation.reset()
        self.guard.set_window(self.start_position, self.correction_limit)
        np.multiply(self.start_position, RAD2DEG, out=self._start_deg)
        np.multiply(self.command_position, RAD2DEG, out=self._sent_deg)
        self.state = RUNNING
        self.fault = ""
        self.connection_id += 1
        self.counters["connects"] += 1
        self.last_ipoc = rx.ipoc
        self.ipoc_step = 0                  # learned again from this session's second datagram
        self._off_grid = 0
        self._rejected_ipoc = 0
        self._meas_ipoc = rx.ipoc
        self.pending_ipoc = rx.ipoc
        self.rx_time = self.udp.rx_time
        self._last_rx = self.udp.rx_time
        self._last_valid = self.udp.rx_time
        self._reply_to = self.udp.src
        self.udp.latch(self.udp.src)
        self.cycles_since_last = 1
        self._consecutive_bad = 0
        self._answer_in_error = False
        self._first = False

    def _session_changed(self, now: float) -> bool:
        # ASPos (the KRL setpoint) is constant within one RSI session: the robot
        # restarted RSI elsewhere (at the same pose AK would mean the same: harmless)
        self.counters["session_changes"] += 1
        self.pending_ipoc = None
        if self.auto_reconnect:
            self._swap()
            self._latch(now)
            self._event("warn", "RSI session changed (ASPos moved): start pose latched again")
            return True
        self._set_fault("RSI session changed (ASPos moved); restart needed")
        return False

    def _connect(self, data, now: float, new_session: bool) -> bool:
        """First valid datagram of a session: latch start pose and the sender's address."""
        c = self.counters
        if self._first and len(data) < self.min_first_datagram:
            c["short_first_datagrams"] += 1
            self._first = False
            return False
        self._first = False
        self._prepare_scratch()
        try:
            self._scratch.parse(data)
        except RsiProtocolError:
            c["bad_datagrams"] += 1
            self._count_wrong_mode(data)
            return False
        silence = self.udp.rx_time - self._last_valid
        old = self._reply_to
        self._swap()
        self._latch(now)
        src = self.udp.src
        if new_session:
            c["new_sessions"] += 1
            moved = f" (port {old[1]} before)" if old is not None and old[1] != src[1] else ""
            self._event("warn", f"new RSI session from {src[0]}:{src[1]}{moved} after {silence:.1f} s "
                                f"without a valid datagram: re-latched (IPOC {self.rx.ipoc})")
        else:
            self._event("info", f"RSI session from {src[0]}:{src[1]} latched (IPOC {self.rx.ipoc})")
        return True

    def _count_bad(self) -> None:
        if self.state == RUNNING:
            self._consecutive_bad += 1
            if self._consecutive_bad >= self.max_consecutive_faults:
                self.counters["persistent_faults"] += 1
                self._set_fault(f"{self._consecutive_bad} consecutive malformed RSI datagrams", answer=True)
