"""Robot side of KUKA RSI, simulated (ROS-free): a KR C4 sending every 4 ms.

Each cycle the simulator sends a state datagram from its own UDP socket to
the host, waits until the next cycle for the reply echoing IPOC, then applies
it like RSI's AXISCORR object:

* ``position`` mode (#ABSOLUTE, HOLDON=1): target = start + AK; a missing
  reply keeps the last AK.
* ``velocity`` mode (#RELATIVE, HOLDON=0): target += VelCmd; a missing reply
  adds nothing (the robot stops for that cycle).

The correction is clamped to +-90 deg (AXISCORR) and a correction outside the
window stops RSI (AXISCORRMON), as does a target outside the joint limits
(software limit switch). Late or missing replies are counted cumulatively;
at ``max_late`` (100) RSI stops. ``host_missed`` counts the cycles whose state
datagram went out intact (no injected fault) and got no reply in time: the
late RSI replies the host is to blame for. A first-order servo lag is optional.

A KR C4 keeps its clock; this process may not (a loaded or virtual host can
stall it for milliseconds). Its own stalls are not blamed on the host: a
cycle that starts more than ``overrun_tolerance`` late re-anchors the clock at
now (the robot's time stood still, IPOC advances by one cycle; ``overruns``),
and a reply is due one period after the state datagram actually went out.
With ``shared_cpu`` (the host's I/O pinned to the simulator's CPU, as
``smach_peg.launch`` does in simulation) a stall of that CPU froze the host as
well: while it waits for the reply the simulator wakes every ``freeze_slice``
(0.25 ms), and a wake-up more than ``freeze_threshold`` (0.2 ms) after the time it
asked for means it was not running for ``now - wake`` (``freezes``, ``frozen_us``).
That time is given back to the host (the deadline moves, ``credited_us``) only while
the freeze credit holds: the priority audit (:mod:`.rt_audit`, read back from the
kernel, before the first cycle and whenever the supervisor repeats it) finds the
simulator real-time, pinned to that CPU, and above every host thread that can run
there, so that nothing of the host's could have kept it from running. Every reply
late by the wall clock (after one period from the send, or missing) is classified
per IPOC: ``freeze_credited_cycles`` (a freeze was credited in that cycle) or
``host_late_not_explained_by_freeze``; both add up to ``late_wall_clock``.
(The host's I/O child spins while it waits for its controller, so that CPU is busy
and a timely wake-up is prompt; on an idle CPU a virtual machine wakes a sleeper late
by up to a millisecond, which is why this is not done without a shared CPU.)

With ``limits`` the robot side judges the motion it executed, per cycle and joint:
position, velocity (step / period) and acceleration against the limits, with the
wire's rounding as tolerance, counted by cause (``command``, ``missing_reply``; see
:meth:`RsiSimulator._judge`): ``limit_violations*`` in :meth:`RsiSimulator.counters`.

Fault injection (seeded): ``drop_rate``, ``delay_ms``/``delay_rate``,
bursts of ``burst_length`` dropped datagrams every ``burst_period`` cycles,
``duplicate_rate``, ``reorder_rate``, ``garbage_rate``; one-off faults from the
robot's own socket with ``inject`` (an IPOC jump, a position glitch).

The simulator also records what the host commanded, per reply (velocity =
increment / cycle, acceleration = change of that per reply), and what the
simulated robot did, so tests can check the limits "as seen by the robot".

The simulator is made of parts, one job each: this module's cycle (clock, reply reception with the
freeze accounting, the control channel), :mod:`.rsi_sim_sender` (``Faults``, ``StateSender``: state
datagrams, injected faults, the send queue), :mod:`.rsi_sim_axes` (``AxisCorrection``: a reply applied
to the axes, RSI's monitors, the motion judged) and :mod:`.rsi_sim_counters` (``RobotCounters``:
counters and stats).

Units: degrees on the wire and in the ``*_deg`` arguments; stats in SI.
"""
from __future__ import annotations

import collections
import random
import select
import socket
import struct
import time
from typing import Any, Sequence

import numpy as np

from ..exceptions import ConfigError, RsiProtocolError
from ..kr6 import KR6_HOME_DEG
from ..limits import MotionJudge
from .kuka_rsi.rsi_xml import DEG2RAD, N_AXES, RAD2DEG, REPLY_DECIMALS, check_mode, parse_reply
from .rsi_sim_axes import AxisCorrection
from .rsi_sim_counters import RTT_BIN_S, RTT_BINS, RobotCounters
from .rsi_sim_sender import Faults, StateSender

#: KR6 R900 sixx joint limits [deg] (kuka_experimental URDF)
KR6_MIN_DEG = (-170.0, -190.0, -120.0, -185.0, -120.0, -350.0)
KR6_MAX_DEG = (170.0, 45.0, 156.0, 185.0, 120.0, 350.0)
_SO_TIMESTAMPNS = 35          # Linux SO_TIMESTAMPNS / SCM_TIMESTAMPNS
_TIMESPEC = struct.Struct("@qq")
_ANC_SIZE = socket.CMSG_SPACE(_TIMESPEC.size)
#: the real-time policy the robot thread asks for (``--realtime``)
ROBOT_RT_REQUEST = ("SCHED_FIFO", 60)
#: stock simulator start pose [deg]: the KR6 home pose
STOCK_START_DEG = KR6_HOME_DEG


class RsiSimulator(StateSender, AxisCorrection, RobotCounters):
    """Simulated KR C4 RSI context (robot side): the cycle clock, the reply's reception, the control channel.

    Its parts: :class:`~.rsi_sim_sender.StateSender` (state datagrams, injected faults),
    :class:`~.rsi_sim_axes.AxisCorrection` (a reply applied to the axes, judged),
    :class:`~.rsi_sim_counters.RobotCounters` (counters and stats).

    Args:
        host: (address, port) of the host's RSI socket.
        mode: ``"velocity"`` or ``"position"``.
        start_deg: start pose A1..A6 [deg].
        bind: local (address, port) of the robot socket (port 0 picks one).
        period: RSI cycle [s].
        servo_tau: first-order servo time constant [s] (0: actual = target).
        correction_limit_deg: AXISCORR/AXISCORRMON window half width [deg].
        min_deg, max_deg: joint limits [deg].
        max_late: late or missing replies (cumulative) that stop RSI.
        faults: fault injection.
        ipoc0: first IPOC (default: from the seed).
        ipoc_step: IPOC advance per cycle [ticks] (None: the period in ms, 4, as a KR C4 in
            IPO mode; kuka_experimental's simulator advances by 1, other controllers by 12).
        trace: keep the last ``trace`` (IPOC, reply values) pairs for ``stats()["trace"]``.
        overrun_tolerance: own lateness [s] at a cycle start after which the simulator
            re-anchors its clock.
        shared_cpu: the host's RSI I/O runs on this simulator's CPU (pinned together),
            so the simulator's own freezes froze the host too: give their time back.
        freeze_slice: with ``shared_cpu``, while waiting for a reply the simulator
            wakes this often [s].
        freeze_threshold: a wake-up later than this [s] is a freeze of the simulator
            (the robot's time stood still; see ``_receive_until``).
        freeze_credit: give the host the time of the simulator's own freezes. None (default):
            only while the priority audit (:mod:`.rt_audit`, run by :meth:`audit_freeze_credit`
            at the start of :meth:`run` and whenever the caller repeats it) finds the
            simulator pinned to the host's RSI I/O CPU at a higher real-time priority; True /
            False: fixed (tests that state the condition themselves).
        limits: joint limits [rad, rad/s, rad/s^2] (a ``JointLimitsArrays`` in A1..A6
            order) the robot side judges its executed motion by (``limit_violations*``);
            None: not judged (those counters read null).
        realtime_requested: what the robot thread asked the kernel for, e.g.
            ("SCHED_FIFO", 60) (for ``rt_policies``; None: nothing).
    """

    def __init__(self, host: tuple[str, int], mode: str = "velocity",
                 start_deg: Sequence[float] = STOCK_START_DEG, bind: tuple[str, int] = ("127.0.0.1", 0),
                 period: float = 0.004, servo_tau: float = 0.0, correction_limit_deg: float = 90.0,
                 min_deg: Sequence[float] = KR6_MIN_DEG, max_deg: Sequence[float] = KR6_MAX_DEG,
                 max_late: int = 100, faults: Faults | None = None, ipoc0: int | None = None,
                 trace: int = 0, overrun_tolerance: float = 0.002, shared_cpu: bool = False,
                 freeze_slice: float = 0.00025, freeze_threshold: float = 0.0002,
                 freeze_credit: bool | None = None, limits=None,
                 realtime_requested: tuple[str, int] | None = None, ipoc_step: int | None = None):
        self.mode = check_mode(mode)
        self.host = (host[0], int(host[1]))
        self.period = float(period)
        self.period_ms = int(round(self.period * 1000))
        if ipoc_step is not None and int(ipoc_step) < 1:
            raise ConfigError("ipoc_step", ipoc_step, "an integer >= 1 (IPOC ticks per cycle)")
        #: IPOC advance per cycle [ticks]
        self.ipoc_step = self.period_ms if ipoc_step is None else int(ipoc_step)
        self.servo_tau = float(servo_tau)
        self.correction_limit = float(correction_limit_deg)
        self.min_deg = np.array(min_deg, dtype=float)
        self.max_deg = np.array(max_deg, dtype=float)
        self.max_late = int(max_late)
        self.overrun_tolerance = float(overrun_tolerance)
        self.shared_cpu = bool(shared_cpu)
        self.freeze_slice = float(freeze_slice)
        self.freeze_threshold = float(freeze_threshold)
        self._credit_fixed = freeze_credit
        self._audited = False
        self.freeze_credit = bool(freeze_credit) if freeze_credit is not None else False
        self.freeze_credit_reason = ("given by the caller" if freeze_credit is not None
                                     else "not audited yet")
        self.rt_policies: dict = {}
        self.realtime_requested = realtime_requested
        # tolerances of the robot's judgement [deg, deg/s, deg/s^2]: the wire carries 6 decimals of a
        # degree; a position is within half a step of what the host meant (AK rounded, or VelCmd
        # increments with the rounding fed back), a step within one, a change of step within two
        lsb = 10.0 ** -REPLY_DECIMALS
        self.tolerance_deg = (0.5 * lsb + 1e-9, lsb / self.period + 1e-9, 2.0 * lsb / self.period ** 2 + 1e-9)
        self.judge = None if limits is None else MotionJudge(
            *(np.asarray(a, dtype=float) * RAD2DEG for a in (limits.min_position, limits.max_position,
                                                             limits.max_velocity, limits.max_acceleration)),
            self.period, self.tolerance_deg)
        self.faults = faults or Faults()
        self._rng = random.Random(self.faults.seed)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        try:    # kernel arrival timestamps of the host's replies
            self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        except OSError:
            pass
        self._rlist = (self.sock,)
        self.address = self.sock.getsockname()
        self.ipoc = int(ipoc0) if ipoc0 is not None else 1_000_000 + self._rng.randrange(1_000_000) * 4
        self.cycle = 0
        self._queue: list[tuple[float, int, bytes]] = []
        self._qn = 0
        self.trace = collections.deque(maxlen=trace) if trace > 0 else None
        self._new_session(np.array(start_deg, dtype=float))

    # session ----------------------------------------------------------------
    def _new_session(self, start_deg: np.ndarray) -> None:
        self.start_deg = start_deg.copy()
        self.actual_deg = start_deg.copy()
        self.target_deg = start_deg.copy()
        self.correction_deg = np.zeros(N_AXES)
        self.velocity_deg_s = np.zeros(N_AXES)
        self.stopped = False
        self.paused = False
        self.stop_reason = ""
        self.late_or_missing = 0
        self.c = {k: 0 for k in ("sent", "dropped", "garbage", "duplicated", "reordered", "delayed",
                                 "replies_ok", "late_replies", "missing_replies", "bad_replies",
                                 "duplicate_replies", "foreign_replies", "cycles", "overruns", "freezes",
                                 "frozen_us", "host_missed", "credited_us", "late_wall_clock",
                                 "freeze_credited_cycles", "host_late_not_explained_by_freeze")}
        # robot-side judgement of the executed motion (limits.MotionJudge, degrees)
        if self.judge is not None:
            self.judge.reset()
        self._judge_p = start_deg.copy()        # executed position of the last cycle [deg]
        self._judge_v = np.zeros(N_AXES)        # executed velocity of this cycle [deg/s]
        self._missing_hist = 0                  # bit k: the reply k cycles ago was missing
        self._cycle_credit = 0.0                # freeze time given back in the current cycle [s]
        self._cycle_wall_late = False           # its reply was late (or missing) by the wall clock
        self._state_intact = False
        n = N_AXES
        self._last_cmd_v = None           # host's commanded velocity of the last reply [rad/s]
        self._last_ak = None
        self._last_reply_cycle = -2
        self.max_cmd_velocity = np.zeros(n)
        self.max_cmd_acceleration = np.zeros(n)
        self.max_cmd_acceleration_cycle = -1
        self.max_robot_velocity = np.zeros(n)
        self.min_position_deg = start_deg.copy()
        self.max_position_deg = start_deg.copy()
        self.max_correction_deg = np.zeros(n)
        # reply round trips of this session as a histogram (RTT_BIN_S bins): bounded for a session of
        # any length (an array of every round trip filled up after 13 min and grew RSS ~7 MB/h until then)
        self._rtt_hist = np.zeros(RTT_BINS, dtype=np.int64)
        self._n_rtt = 0
        self._rtt_max = 0.0              # [s], exact
        self._sent_at = None

    def restart(self, start_deg: Sequence[float] | None = None) -> None:
        """A new RSI session (RSI_OFF/RSI_ON): new start pose (default: where the robot is)."""
        start = self.actual_deg if start_deg is None else np.array(start_deg, dtype=float)
        self._queue.clear()
        self._new_session(np.asarray(start, dtype=float))

    def set_freeze_credit(self, ok: bool, reason: str, rt_policies: dict | None = None) -> None:
        """Turn the freeze credit on or off with the audit's reason (ignored when fixed at construction)."""
        if rt_policies is not None:
            self.rt_policies = dict(rt_policies)
        if self._credit_fixed is not None:
            return
        if not self.shared_cpu:
            self.freeze_credit = False
            self.freeze_credit_reason = "off: no shared CPU with the host (shared_cpu false)"
            return
        self.freeze_credit = bool(ok)
        self.freeze_credit_reason = ("on: " if ok else "off: ") + str(reason)

    def audit_freeze_credit(self) -> dict:
        """Read back this thread's and the host's RSI I/O policies (:mod:`.rt_audit`) and set the credit.

        Scans ``/proc`` (milliseconds): call it between cycles, not inside one; a
        supervising process repeats it with :meth:`SimulatorProcess.audit_freeze_credit`.
        """
        from .rt_audit import audit_freeze_credit
        a = audit_freeze_credit(0, self.host[1], self.realtime_requested)
        self.set_freeze_credit(a["ok"], a["reason"], a["rt_policies"])
        self._audited = True
        return a

    def pause(self) -> None:
        """Stop sending (cable pulled / RSI stopped); ``restart`` starts a new session."""
        self.paused = True

    def _recv(self):
        """One queued reply: (data, addr, arrival as time.monotonic()) or None."""
        try:
            data, anc, _, addr = self.sock.recvmsg(8192, _ANC_SIZE)
        except (BlockingIOError, OSError):
            return None
        now = time.monotonic()
        arrival = now
        for _, typ, raw in anc:
            if typ == _SO_TIMESTAMPNS and len(raw) >= 16:
                sec, nsec = _TIMESPEC.unpack_from(raw)
                age = time.time() - (sec + nsec * 1e-9)
                if 0.0 <= age < 1.0:
                    arrival = now - age
        return data, addr, arrival

    def _receive_until(self, t_end: float, expected: int) -> tuple[float, ...] | None:
        """Serve the send queue and collect the reply for IPOC ``expected``; the cycle ends at ``t_end``.

        Arrival times are the kernel's, so the simulator's own scheduling delays
        do not turn a reply that came in time into a late one (a KR C4 is not late).
        The reply is due one period after the state datagram went out (``t_end``,
        or later when the simulator itself sent it late): the wall-clock deadline. With
        ``shared_cpu``, until it comes the simulator wakes every ``freeze_slice``: a wake-up
        more than ``freeze_threshold`` after the time it asked for means it was not running
        for ``now - wake`` (the intended sleep is not part of it): ``freezes``, ``frozen_us``.
        While the freeze credit holds (``freeze_credit``: the simulator cannot have been kept
        from running by the host, see :mod:`.rt_audit`), a stalled CPU stalled the host alike,
        the robot's time stood still that long and the deadline moves by it (``credited_us``).
        The cycle's credit and whether its reply was late by the wall clock are left in
        ``_cycle_credit`` / ``_cycle_wall_late`` for :meth:`_apply`.
        """
        reply = None
        wall_deadline = t_end    # the reply is due then by the wall clock
        credit = 0.0             # freeze time given back this cycle [s]
        wall_late = True
        wake = None              # when this thread asked to wake up
        try:
            while True:
                now = time.monotonic()
                self._flush(now)
                if reply is None:
                    if self.shared_cpu and wake is not None and now - wake > self.freeze_threshold:
                        frozen = now - wake     # this thread did not run past its wake-up
                        self.c["freezes"] += 1
                        self.c["frozen_us"] += int(frozen * 1e6)
                        if self.freeze_credit:
                            credit += frozen     # the robot's time stood still: give it back
                            self.c["credited_us"] += int(frozen * 1e6)
                    sent = self._sent_at
                    if self._state_intact and sent is not None and sent + self.period > wall_deadline:
                        wall_deadline = sent + self.period   # our own late send must not shorten the host's window
                deadline = wall_deadline + credit        # the robot's clock
                wake = None
                until = t_end if reply is not None else max(t_end, deadline)
                if now < until:
                    wake = until if reply is not None or not self.shared_cpu else min(until, now + self.freeze_slice)
                    if self._queue:
                        wake = min(wake, self._queue[0][0])
                    # select() waits with microsecond resolution (socket timeouts round up to ms)
                    if not select.select(self._rlist, (), (), max(wake - now, 0.0))[0]:
                        continue
                    if self.shared_cpu and reply is None and time.monotonic() - wake > self.freeze_threshold:
                        continue                # frozen inside select(): account for it at the top first
                got = self._recv()              # after the deadline: what arrived while we were not looking
                if got is None:
                    if now >= until:
                        return reply
                    continue
                data, addr, arrival = got
                if addr != self.host:
                    self.c["foreign_replies"] += 1
                    continue
                try:
                    ipoc, vals = parse_reply(self.mode, data)
                except RsiProtocolError:
                    self.c["bad_replies"] += 1
                    continue
                if ipoc == expected and arrival <= deadline and not self.stopped and not self.paused:
                    if reply is None:
                        reply = vals
                        wall_late = arrival > wall_deadline
                        if self._sent_at is not None:
                            rtt = arrival - self._sent_at
                            self._rtt_hist[min(max(int(rtt / RTT_BIN_S), 0), RTT_BINS - 1)] += 1
                            self._n_rtt += 1
                            self._rtt_max = max(self._rtt_max, rtt)
                    else:
                        self.c["duplicate_replies"] += 1
                elif ipoc <= expected:
                    self.c["late_replies"] += 1
                else:
                    self.c["bad_replies"] += 1
        finally:
            self._cycle_credit = credit
            self._cycle_wall_late = wall_late

    def run(self, duration: float | None = None, control=None, max_cycles: int | None = None) -> dict[str, Any]:
        """Run cycles for ``duration`` [s] (None: until a ``"stop"`` on ``control``).

        Args:
            duration: wall time to run [s]; None runs until stopped.
            control: optional channel (``poll()``, ``recv()``, ``send()``, e.g.
                ``StdioControl``) polled once a cycle for the commands
                ``["stats"]``, ``["counters"]``, ``["position"]``, ``["pause"]``,
                ``["restart", start_deg|None]``, ``["inject", kind, value]``,
                ``["freeze_credit", ok, reason, rt_policies]``, ``["stop"]``; each is answered with
                the stats (``counters``, ``freeze_credit``: the counters; ``position``:
                ``{"actual": [rad] A1..A6}``, the robot's measured axis positions).
            max_cycles: stop after this many cycles.
        """
        if not self._audited:
            self.audit_freeze_credit()      # before the first cycle: it reads /proc
        t = time.monotonic()
        t_stop = None if duration is None else t + duration
        n = 0
        while (t_stop is None or t < t_stop) and (max_cycles is None or n < max_cycles):
            n += 1
            active = not (self.stopped or self.paused)
            self._sent_at = None
            if active:
                self._send_state(t)
            expected = self.ipoc
            reply = self._receive_until(t + self.period, expected)
            if active:
                self._apply(reply)
                self.c["cycles"] += 1
            self.ipoc += self.ipoc_step
            self.cycle += 1
            t += self.period
            if control is not None and control.poll() and self._serve_control(control, control.recv()):
                break
            now = time.monotonic()
            if now - t > self.overrun_tolerance:   # this process stalled: the robot's time stood still
                self.c["overruns"] += 1
                t = now
        return self.stats()

    def _serve_control(self, control, msg: list) -> bool:
        """Answer one command from the control channel (see :meth:`run`); True on ``"stop"``."""
        if msg[0] == "stop":
            control.send(self.stats())
            return True
        if msg[0] == "counters":       # cheap, unlike the stats' percentiles
            control.send(self.counters())
        elif msg[0] == "freeze_credit":   # the supervisor's audit: [ok, reason, rt_policies]
            self.set_freeze_credit(bool(msg[1]), str(msg[2]), msg[3] if len(msg) > 3 else None)
            control.send(self.counters())
        elif msg[0] == "position":     # cheap too: six numbers
            control.send({"actual": [float(v) for v in self.actual_deg * DEG2RAD]})
        else:
            if msg[0] == "pause":
                self.pause()
            elif msg[0] == "inject":
                self.inject(msg[1], msg[2])
            elif msg[0] == "restart":
                self.restart(msg[1] if len(msg) > 1 else None)
            control.send(self.stats())
        return False

    def close(self) -> None:
        self.sock.close()
