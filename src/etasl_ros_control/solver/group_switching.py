"""The activate_cmd and monitor bookkeeping of a :class:`~.task_solver.TaskSolver`: which groups are active.

Index arrays from the compiled layout (rows, monitors and latches per group), prepared switches applied
with a fixed amount of work per task, the activity written into the cycle's parameters, latches
refreshed on activation, and the monitors' firing turned into events and activate_cmds. A mixin of
``TaskSolver``: it works on the solver's evaluator ``ev``, ``layout``, ``ctx``, ``time`` and ``stats``.
"""
from __future__ import annotations

import numpy as np

from ..qp.problem import Layout
from ..task.context import TaskContext
from ..task.monitors import monitor_action
from .activate_cmd import MAX_CMD_LENGTH, MAX_CMD_TOKENS, GroupSwitch, parse_activate_cmd

__all__ = ["GroupSwitching"]


class GroupSwitching:
    """Groups, latches and monitors of a task solver: activate_cmd switches and monitor events."""

    def _setup_groups(self, ctx: TaskContext, layout: Layout) -> None:
        """Group, row, monitor and latch index arrays (only ``global`` active)."""
        self.groups = list(layout.groups)
        self._gidx = gidx = {group: i for i, group in enumerate(self.groups)}
        rows = layout.row_index
        order = np.concatenate([rows["soft_eq"], rows["hard"], rows["soft_ineq"]]).astype(int)
        self._row_order = order
        self._row_group = np.array([gidx[ctx.rows[i].group] for i in order], dtype=int)
        self._group_active = np.zeros(len(self.groups), dtype=bool)
        self._group_active[gidx["global"]] = True
        self._mon_group = np.array([gidx[monitor.group] for monitor in ctx.monitors], dtype=int)
        nmon = len(ctx.monitors)
        self._mon_armed = self.ev.p[layout.mon_armed_slice]      # views into the parameter vector
        self._mon_fired = self.ev.mon_state[:nmon]
        self._mon_armed_next = self.ev.mon_state[nmon:]
        self._latch_group = np.array([gidx[latch.group] for latch in ctx.latches], dtype=int)
        self._latch_sign = np.array([latch.mode == "sign" for latch in ctx.latches], dtype=bool)
        self._act_dirty = True
        self.groups_version = 0

    @property
    def active_groups(self) -> list[str]:
        return [group for group, active in zip(self.groups, self._group_active) if active]

    def prepare_switch(self, cmd: str, max_length: int | None = MAX_CMD_LENGTH,
                       max_tokens: int | None = MAX_CMD_TOKENS) -> tuple[GroupSwitch | None, str]:
        """Parse and validate ``cmd`` into a GroupSwitch (any thread: reads only the task's fixed layout).

        Returns (switch, "") or (None, reason); a refused command changes nothing.
        """
        ops, err = parse_activate_cmd(cmd, self.groups, max_length, max_tokens)
        if err:
            return None, err
        return self._switch_from_ops(ops, cmd), ""

    def _switch_from_ops(self, ops: list[tuple[str, list[str]]], cmd: str = "") -> GroupSwitch:
        op = np.zeros(len(self.groups), dtype=np.int8)       # +1 / -1 / 0 per group: the last token wins
        for sign, names in ops:
            value = 1 if sign == "+" else -1
            for group in names:
                op[self._gidx[group]] = value
        return self._switch_from_op(op, cmd)

    def _switch_from_op(self, op: np.ndarray, cmd: str) -> GroupSwitch:
        plus = op > 0
        return GroupSwitch(activate=plus, deactivate=op < 0, latches=plus[self._latch_group],
                           monitors=plus[self._mon_group], command=cmd)

    def merge_switches(self, first: GroupSwitch, then: GroupSwitch) -> GroupSwitch:
        """One switch with the effect of ``first`` followed by ``then`` (per group, ``then`` wins)."""
        op = np.where(then.activate, 1, np.where(then.deactivate, -1,
                                                 np.where(first.activate, 1, np.where(first.deactivate, -1, 0))))
        cmd = (first.command + " " + then.command).strip()
        return self._switch_from_op(op.astype(np.int8), cmd[:200])

    def activate_cmd(self, cmd: str) -> tuple[bool, str]:
        """Apply an activate_cmd string now; on any bad token nothing changes."""
        sw, err = self.prepare_switch(cmd, None, None)
        if sw is None:
            return False, err
        self.apply_switch(sw)
        return True, ""

    def _apply(self, ops: list[tuple[str, list[str]]]) -> None:
        self.apply_switch(self._switch_from_ops(ops))

    def apply_switch(self, sw: GroupSwitch) -> None:
        """Apply a prepared switch (the loop thread): fixed work per task, not per command token."""
        act = self._group_active
        before = act.copy()
        plus = sw.activate
        act[sw.deactivate] = False
        act[plus] = True
        if plus.any():
            tstart = self.ev.p[self.layout.tstart_slice]
            tstart[plus] = self.time
            if sw.latches.any():
                self._latch_selected(sw.latches)
            self._mon_armed[sw.monitors] = 0.0
        self._act_dirty = True
        if (act != before).any():
            self.groups_version += 1
            self.stats["group_switches"] += 1
            self.last_group_switch_cycle = self.stats["cycles"]

    def _latch(self, group_index: int) -> None:
        self._latch_selected(self._latch_group == group_index)

    def _latch_selected(self, sel: np.ndarray) -> None:
        """Latch the selected latches (bool per latch) from one evaluation at the current
        configuration and inputs (they may have changed since the last cycle)."""
        if not sel.any():
            return
        self.ev()
        vals = self.ev.latch[sel]
        vals = np.where(self._latch_sign[sel], np.where(vals >= 0, 1.0, -1.0), vals)
        self.ev.p[self.layout.latch_slice][sel] = vals

    def _write_activity(self) -> None:
        self.ev.p[self.layout.act_slice] = self._group_active[self._row_group]
        self.ev.p[self.layout.mon_act_slice] = self._group_active[self._mon_group]
        self._act_dirty = False


    def _monitors(self) -> None:
        """Edge detection ran inside the compiled function; here: keep state, fire events."""
        if self.events:
            self.events.clear()
        if not self._mon_fired.size:
            return
        self._mon_armed[:] = self._mon_armed_next
        if not self._mon_fired.any():
            return
        for i in np.nonzero(self._mon_fired)[0]:
            payloads, cmd = monitor_action(self.ctx.monitors[i])
            self.events.extend(payloads)
            self.stats["monitor_events"] += 1
            if cmd:
                ops, err = parse_activate_cmd(cmd, self.groups)
                if not err and ops:
                    self._apply(ops)
