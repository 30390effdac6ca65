"""The reply path of an :class:`~.link.RsiLink`: a velocity command limited, integrated, encoded and sent.

Each reply: the position guard (joint limits and the RSI correction window), the velocity
saturation (or a braking step toward 0 within the acceleration limits, all joints scaled alike), the
integrator, then degrees on the wire: AK (absolute correction from the start pose, position mode)
or VelCmd increments with the quantisation error fed back (velocity mode). Latency and late replies
are counted. A part of ``RsiLink`` (its state lives there). Units: rad, rad/s; degrees only on the wire.
"""
from __future__ import annotations

import time

import numpy as np

from ...limits import braking_step
from .rsi_xml import N_AXES, RAD2DEG, REPLY_DECIMALS, format_reply

__all__ = ["RsiReplier"]


class RsiReplier:
    """Answer the pending datagram: the controller's command (limited) or a braking step."""

    def reply(self, velocity_command: np.ndarray) -> bool:
        """Limit ``velocity_command`` [rad/s], integrate it and answer the pending datagram.

        A non-finite command is a bad input: the last limited command is kept.
        Returns False when there is nothing to answer.
        """
        ipoc = self.pending_ipoc
        if ipoc is None:
            return False
        v = self._v
        v[:] = velocity_command
        if not np.all(np.isfinite(v)):
            self.counters["bad_commands"] += 1
            v[:] = self.command_velocity
        self._send(v, ipoc)
        self.pending_ipoc = None
        return True

    def brake(self) -> bool:
        """Answer the pending datagram with a braking step (controller too late or absent)."""
        ipoc = self.pending_ipoc
        if ipoc is None:
            return False
        self._brake_reply(ipoc)
        self.counters["braking_replies"] += 1
        self.pending_ipoc = None
        return True

    def _brake_reply(self, ipoc: int) -> None:
        # the next step toward 0 within amax, all joints scaled alike: the tool keeps its path
        sat = self.saturation
        braking_step(sat.prev, sat.amax, self.period, out=self._v)
        self._send(self._v, ipoc, braking=True)

    def _send(self, v: np.ndarray, ipoc: int, braking: bool = False) -> None:
        dt = self.period
        pos = self.command_position
        c = self.counters
        c["position_guard_events"] += self.guard.enforce(v, pos, dt)
        changed = self.saturation.enforce(v, dt)
        if braking:
            # the braking step is made by the saturation on purpose: not a saturated command
            self.saturation.events -= changed
        else:
            c["saturation_events"] += changed
        n = self.guard.clamp(v, pos, dt)
        if n:
            c["position_clamps"] += n
            self.saturation.prev[:] = v
        self.command_velocity[:] = v
        self._prev_cmd[:] = pos
        v *= dt
        pos += v
        cmd_deg = self._cmd_deg
        np.multiply(pos, RAD2DEG, out=cmd_deg)
        out = self._out
        if self.mode == "position":
            cmd_deg -= self._start_deg        # AK: absolute correction from the start pose
            for i in range(N_AXES):
                out[i] = round(cmd_deg[i], REPLY_DECIMALS)
        else:
            sent = self._sent_deg              # VelCmd: increment; quantisation error is fed back
            for i in range(N_AXES):
                inc = round(cmd_deg[i] - sent[i], REPLY_DECIMALS)
                out[i] = inc
                sent[i] += inc
        self.udp.send(format_reply(self.mode, out, ipoc), self._reply_to)
        c["replies"] += 1
        self._answered_since_base += 1
        lat = time.monotonic() - self.rx_time
        self.last_latency = lat
        if lat > self.max_latency:
            self.max_latency = lat
        self._last_send_time = self.rx_time + lat
        if lat > self.late_reply:
            c["late_replies"] += 1
            self.late_log.append((time.time(), "late", lat))
