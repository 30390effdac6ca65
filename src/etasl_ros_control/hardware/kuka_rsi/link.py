"""RSI host protocol state machine (ROS-free): socket, parser, limits, replies.

One ``RsiLink`` owns the socket and everything that has to happen inside the
4 ms RSI cycle: accept the robot's datagram, answer it (echoing IPOC) with a
limited command, brake on bad datagrams, detect silence. ``KukaRsiHW`` wraps
it as a RobotHW, either in its own thread of control (inline) or in a child
process (``io_process=True``).

States: ``connecting`` (waiting for the first valid datagram, which latches
the start pose and the robot's address), ``running``, ``error`` (``fault``
says why; the controller does not run; ``restart()`` goes back to
``connecting``), ``closed``. In the error state after persistent malformed
datagrams (same RSI session) the robot keeps being answered with braking
steps to stand-still; after a silence or an RSI session change nothing is
answered (the start pose is unknown) until the link reconnects.

Sessions: the first valid datagram of a session latches the robot's address
*and* port; every other sender is dropped (``foreign_datagrams``) and a reply
always goes to the sender of the datagram it answers. A session ends with a
silence of ``timeout`` (no valid datagram): the port latch is released, the
IP address is kept, and (``auto_reconnect``, or after ``restart()``) the next
valid datagram from that address starts a new session whatever its IPOC (a
KR C4's IPOC is a controller timestamp that goes on counting, the simulator's
starts again) and from whatever port. In position mode a changed ASPos is a
new session too. Each (re)latch is recorded in ``events``.

Plausibility of a datagram of the running session:

* IPOC: the step since the last accepted datagram must be a multiple of the
  period and may lead the kernel receive-time interval between the two by at
  most ``max_ipoc_lead_cycles`` cycles; otherwise the datagram is ignored
  (``implausible_ipoc``) and never advances the cycle count. An IPOC that
  lags the wall clock (the robot stalled, or re-anchored after an overrun)
  is always accepted.
* positions: no joint may have moved further since the last valid
  measurement than ``position_jump_factor`` x its velocity limit over the
  IPOC interval plus ``position_jump_tol``; a jump is counted
  (``position_jumps``), not taken, and answered like a malformed datagram.

The link is made of parts, one job each: this module's receive path (wait, parse, take a datagram
or answer a bad one), :mod:`.session` (``RsiSession``: latch, fault, silence watchdog, restart),
:mod:`.ipoc_clock` (``IpocClock``: IPOC and position plausibility, cycles, lost replies) and
:mod:`.reply` (``RsiReplier``: the command limited, integrated, encoded and sent); the socket is
:mod:`.udp`, the counters are ``COUNTER_NAMES`` in ``counters``.

Units: rad, rad/s inside; degrees only on the wire; time in s (monotonic).
"""
from __future__ import annotations

import collections
import math
import re
import time

import numpy as np

from ...limits import JointLimitsArrays, VelocityJointSaturation
from ...exceptions import HardwareInterfaceError, RsiProtocolError
from .guard import PositionGuard
from .ipoc_clock import IpocClock
from .reply import RsiReplier
from .rsi_xml import N_AXES, RsiState, check_mode, parse_ipoc
from .session import CLOSED, CONNECTING, ERROR, RUNNING, RsiSession
from .udp import RsiUdpSocket

#: late/missed replies kept with their wall time in ``RsiLink.late_log``
LATE_LOG_LEN = 32
#: session events kept in ``RsiLink.events``
EVENT_LOG_LEN = 64

COUNTER_NAMES = (
    "received", "foreign_datagrams", "truncated", "sent", "send_errors",
    "connects", "short_first_datagrams", "bad_datagrams", "braking_replies", "unanswered_datagrams",
    "stale_datagrams", "skipped_datagrams", "missed_cycles", "replies", "late_replies",
    "missed_replies", "saturation_events", "position_guard_events", "position_clamps",
    "bad_commands", "timeouts", "persistent_faults", "error_state_replies", "lost_replies",
    "error_state_ignored", "session_changes", "implausible_ipoc", "position_jumps", "new_sessions",
    "wrong_mode_datagrams", "ipoc_step",
)


class RsiLink(RsiSession, IpocClock, RsiReplier):
    """Host side of one RSI connection: the receive path (wait, parse, take or answer bad datagrams).

    Its parts: :class:`~.session.RsiSession` (latch, fault, silence, restart), :class:`~.ipoc_clock.IpocClock`
    (IPOC and position plausibility, cycles, lost replies), :class:`~.reply.RsiReplier` (the reply path).

    Args:
        mode: ``"velocity"`` (VelCmd increments, RSI_ON #RELATIVE) or
            ``"position"`` (AK absolute corrections, RSI_ON #ABSOLUTE).
        limits: joint limits in A1..A6 order (velocity limits required).
        bind_host, bind_port: local UDP address.
        robot_host, robot_port: accepted source ("" / 0 = any) before a session
            latches the robot's address and port.
        period: RSI cycle [s] (0.004 for IPO mode).
        timeout: silence that ends the session and is fatal [s] (1.0).
        correction_limit: half width of the RSI correction window around the
            start pose [rad] (AXISCORR/AXISCORRMON, 90 deg).
        max_consecutive_faults: bad datagrams in a row that make the fault
            persistent (error state) [-].
        late_reply: reply latency counted as late [s].
        min_first_datagram: a first datagram shorter than this is dropped [bytes].
        auto_reconnect: in error state after a silence, let a new robot session
            (valid datagrams from the latched address) reconnect without ``restart()``.
        position_margin: distance kept from joint limits and the RSI window [rad].
        reply_margin: network round trip allowance [s]: a reply sent later
            than (arrival of the next datagram - reply_margin) is taken as too
            late for the robot (position mode, when no Delay tells).
        max_ipoc_lead_cycles: how many cycles an IPOC may run ahead of the
            kernel receive-time interval since the last accepted datagram [-].
        position_jump_factor: multiple of the velocity limit a measured joint
            may have moved at over the IPOC interval [-].
        position_jump_tol: and this much more [rad] (measurement noise).
    """

    def __init__(self, mode: str, limits: JointLimitsArrays, bind_host: str = "0.0.0.0",
                 bind_port: int = 49152, robot_host: str = "", robot_port: int = 0,
                 period: float = 0.004, timeout: float = 1.0, correction_limit: float = math.radians(90.0),
                 max_consecutive_faults: int = 25, late_reply: float = 0.0035,
                 min_first_datagram: int = 100, auto_reconnect: bool = False,
                 position_margin: float = math.radians(0.5), reply_margin: float = 0.0003,
                 max_ipoc_lead_cycles: int = 3, position_jump_factor: float = 1.5,
                 position_jump_tol: float = math.radians(0.1)):
        self.mode = check_mode(mode)
        if len(limits.names) != N_AXES:
            raise HardwareInterfaceError(f"RSI drives {N_AXES} axes, got limits for {limits.names}")
        if not (timeout > 0 and period > 0 and max_ipoc_lead_cycles >= 0 and position_jump_factor >= 1.0
                and position_jump_tol >= 0):
            raise HardwareInterfaceError(
                f"RSI: timeout {timeout!r} s and period {period!r} s must be > 0, max_ipoc_lead_cycles "
                f"{max_ipoc_lead_cycles!r} >= 0, position_jump_factor {position_jump_factor!r} >= 1, "
                f"position_jump_tol {position_jump_tol!r} rad >= 0")
        self.period = float(period)
        self.period_ms = self.period * 1000.0
        #: a KR C4's IPOC step per cycle [ms ticks] (only to say when a robot's step differs)
        self._period_ticks = int(round(self.period_ms))
        #: the robot's IPOC advance per cycle, learned from each session's first two valid datagrams (0: not yet)
        self.ipoc_step = 0
        self._off_grid = 0                    # off-grid steps that fit a finer grid, since learning
        self._rejected_ipoc = 0               # implausible IPOCs since the last valid datagram
        # a malformed datagram holding the other mode's element comes from a robot in the other mode
        # (regexes: the socket hands on a memoryview of its buffer, which ``in`` cannot search)
        self._other_mode_tag = re.compile(rb"<AIPos\s" if self.mode == "velocity" else rb"<Pos\s")
        self._own_mode_tag = re.compile(rb"<Pos\s" if self.mode == "velocity" else rb"<AIPos\s")
        self.timeout = float(timeout)
        self.correction_limit = float(correction_limit)
        self.max_consecutive_faults = int(max_consecutive_faults)
        self.late_reply = float(late_reply)
        self.min_first_datagram = int(min_first_datagram)
        self.auto_reconnect = bool(auto_reconnect)
        self.reply_margin = float(reply_margin)
        self.max_ipoc_lead_cycles = int(max_ipoc_lead_cycles)
        self.position_jump_tol = float(position_jump_tol)
        #: per-cycle motion bound of each joint before the tolerance [rad per cycle]
        self._jump_per_cycle = np.abs(limits.max_velocity) * self.period * float(position_jump_factor)
        self.counters: dict[str, int] = {k: 0 for k in COUNTER_NAMES}
        self.udp = RsiUdpSocket(bind_host, bind_port, robot_host, robot_port, counters=self.counters)
        self.rx = RsiState(mode)
        self._scratch = RsiState(mode)       # parse target; swapped with rx when a datagram is taken
        self.saturation = VelocityJointSaturation(limits)
        self.guard = PositionGuard(limits, margin=position_margin)
        self.state = CONNECTING
        self.fault = ""
        self.connection_id = 0
        #: start pose of this connection [rad] (ASPos / first Pos)
        self.start_position = np.zeros(N_AXES)
        #: last commanded position [rad] (the integrator)
        self.command_position = np.zeros(N_AXES)
        #: last limited velocity command [rad/s]
        self.command_velocity = np.zeros(N_AXES)
        #: reply latency of the last cycle and the maximum seen [s]
        self.last_latency = 0.0
        self.max_latency = 0.0
        self.last_ipoc = -1
        self.pending_ipoc: int | None = None
        self.rx_time = 0.0
        self.cycles_since_last = 1
        self._last_valid = time.monotonic()   # arrival of the last valid datagram [s]
        self._last_rx = 0.0                   # arrival of the last accepted (answered) datagram [s]
        self._meas_ipoc = -1                  # IPOC of the last position taken
        self._reply_to: tuple[str, int] | None = None
        self._consecutive_bad = 0
        self._first = True
        self._alloc_buffers()
        self._base_ipoc = -1
        self._base_delay = 0
        self._answered_since_base = 0
        self._answer_in_error = False
        self._assumed_lost = 0
        self._last_send_time = 0.0
        #: the last late/missed replies: (time.time() [s], kind, latency [s]); diagnostics only
        self.late_log: collections.deque = collections.deque(maxlen=LATE_LOG_LEN)
        #: session events: (time.time() [s], level "info"/"warn"/"error", text); the owner logs them
        self.events: collections.deque = collections.deque(maxlen=EVENT_LOG_LEN)

    def _alloc_buffers(self) -> None:
        """Work arrays of the cycle path, made once (nothing is allocated per cycle)."""
        self._v = np.zeros(N_AXES)
        self._d = np.zeros(N_AXES)
        self._b = np.zeros(N_AXES)
        self._out = [0.0] * N_AXES
        self._start_deg = np.zeros(N_AXES)
        self._sent_deg = np.zeros(N_AXES)
        self._cmd_deg = np.zeros(N_AXES)
        self._prev_cmd = np.zeros(N_AXES)

    # state ------------------------------------------------------------
    @property
    def last_command(self) -> np.ndarray:
        """Velocity of the last reply sent [rad/s]: the controller's command or a braking step."""
        return self.saturation.prev

    @property
    def address(self) -> tuple[str, int]:
        """Bound (host, port) of the socket."""
        return self.udp.address

    @property
    def peer(self) -> tuple[str, int] | None:
        """(host, port) of the robot latched for this session, or None."""
        return self.udp.latched

    @property
    def status(self) -> str:
        """``connecting``, ``running``, ``closed`` or ``error: <reason>``."""
        return f"error: {self.fault}" if self.state == ERROR else self.state

    def _swap(self) -> None:
        """Take the datagram parsed into the scratch state."""
        self.rx, self._scratch = self._scratch, self.rx

    def _prepare_scratch(self) -> None:
        # values a datagram may omit (Delay, Eff) continue from the last one taken
        sc, rx = self._scratch, self.rx
        sc.delay = rx.delay
        sc.effort[:] = rx.effort

    # receive ------------------------------------------------------------
    def wait(self, timeout: float) -> bool:
        """Block until a valid datagram awaits its reply; False on timeout or error state.

        Bad datagrams are answered here (braking step) when their IPOC parses;
        stale (duplicate/reordered) and implausible ones are ignored; when several
        datagrams are queued only the newest is answered. A silence longer than
        ``self.timeout`` ends the session (error state while running).
        """
        if self.state == CLOSED:
            return False
        c = self.counters
        udp = self.udp
        if self.pending_ipoc is not None:
            c["missed_replies"] += 1   # the previous datagram was never answered
            self.late_log.append((time.time(), "missed", time.monotonic() - self.rx_time))
            self.pending_ipoc = None
        now = time.monotonic()
        deadline = now + timeout
        while True:
            if self.pending_ipoc is not None:
                data = udp.recv(0.0)   # a newer datagram already queued? answer only that
                if data is None:
                    return True
            else:
                limit = deadline
                if udp.latched is not None:
                    limit = min(deadline, self._last_valid + self.timeout)
                data = udp.recv(limit - now)
            now = time.monotonic()
            if data is None:
                if udp.latched is not None and now - self._last_valid >= self.timeout:
                    was_running = self.state == RUNNING
                    self._end_session(now)
                    if was_running:
                        return False
                if now >= deadline:
                    return False
                continue
            if udp.latched is not None and udp.rx_time - self._last_valid >= self.timeout:
                self._end_session(udp.rx_time)    # this datagram came after the session had ended
            self._handle(data, now)
            if self.pending_ipoc is None and now >= deadline:
                return False

    def _handle(self, data, now: float) -> bool:
        """Process one datagram the socket handed on; True when it is a valid new cycle to answer."""
        c = self.counters
        if self.state == CONNECTING:
            return self._connect(data, now, new_session=False)
        if self.state == ERROR and not self._answer_in_error:
            if self.auto_reconnect and self.udp.latched is None:
                return self._connect(data, now, new_session=True)
            c["error_state_ignored"] += 1
            return False
        ipoc, ok = self._parse(data)
        if ipoc is None or ipoc <= self.last_ipoc:
            if ok:
                c["stale_datagrams"] += 1
            else:
                c["unanswered_datagrams"] += 1
                self._count_bad()
            return False
        if not self._ipoc_plausible(ipoc, ok):
            c["implausible_ipoc"] += 1
            self._rejected_ipoc += 1
            return False
        if ok and self.mode == "position" and self.state == RUNNING and \
                np.max(np.abs(self._scratch.setpoint - self.start_position)) > 1e-3:
            return self._session_changed(now)
        if ok and not self._position_plausible(ipoc):
            c["position_jumps"] += 1
            ok = False
        if not ok:
            self._answer_bad(ipoc)
            return False
        return self._take(ipoc)

    def _parse(self, data) -> tuple[int | None, bool]:
        """Parse into the scratch state: (IPOC or None when unreadable, well-formed)."""
        self._prepare_scratch()
        try:
            return self._scratch.parse(data), True
        except RsiProtocolError:
            self.counters["bad_datagrams"] += 1
            self._count_wrong_mode(data)
            return parse_ipoc(data), False

    def _count_wrong_mode(self, data) -> None:
        """A malformed datagram in the other mode's format: the robot's RSI_ON mode differs from ours."""
        if self._other_mode_tag.search(data) is not None and self._own_mode_tag.search(data) is None:
            self.counters["wrong_mode_datagrams"] += 1

    def _answer_bad(self, ipoc: int) -> None:
        """A malformed (or implausible position) datagram with a readable IPOC: answer a braking step."""
        c = self.counters
        if self.pending_ipoc is not None:
            c["skipped_datagrams"] += 1
            self.pending_ipoc = None
        self._step_cycles(ipoc)
        if self.mode == "position" and self._last_send_time > self.udp.rx_time - self.reply_margin:
            # No Delay to tell whether our last reply was applied. The robot sends
            # a datagram right after its deadline: a reply sent later than
            # (arrival of this one - margin) came too late, and the robot holds the
            # AK before it (HOLDON=1). Step back rather than risk a double step.
            self.command_position[:] = self._prev_cmd
            self._assumed_lost += 1
            c["lost_replies"] += 1
        self.rx_time = self.udp.rx_time
        self._reply_to = self.udp.src
        self._brake_reply(ipoc)
        c["braking_replies"] += 1
        self._count_bad()

    def _take(self, ipoc: int) -> bool:
        """A valid datagram of the running session: pending for the controller (braked in error state)."""
        c = self.counters
        self._swap()
        if self.pending_ipoc is not None:
            c["skipped_datagrams"] += 1
            self.pending_ipoc = None
        self._learn_step(ipoc)
        self._step_cycles(ipoc)
        self._meas_ipoc = ipoc
        self._last_valid = self.udp.rx_time
        self._rejected_ipoc = 0
        self._reply_to = self.udp.src
        if self.mode == "position":
            self._check_lost_reply(ipoc)
        if self.state == ERROR:
            # controller is not running: hold the robot (brake to stand-still)
            self.rx_time = self.udp.rx_time
            self._brake_reply(ipoc)
            c["error_state_replies"] += 1
            return False
        self._consecutive_bad = 0
        self.pending_ipoc = ipoc
        self.rx_time = self.udp.rx_time
        return True

    # reply --------------------------------------------------------------
    def close(self) -> None:
        if self.state != CLOSED:
            self.state = CLOSED
            self.udp.close()
