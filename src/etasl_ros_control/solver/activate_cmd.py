"""activate_cmd: the group-switch command strings, parsed and prepared for the cycle.

``+name`` activates a group (and resets its start time), ``-name`` deactivates it, ``-prefix*`` every
group with that prefix; :func:`parse_activate_cmd` validates a whole command, :class:`GroupSwitch` is
one prepared for the loop thread (:meth:`~.group_switching.GroupSwitching.prepare_switch`).
"""
from __future__ import annotations

import dataclasses
import re
from typing import Sequence

import numpy as np

__all__ = ["GroupSwitch", "MAX_CMD_LENGTH", "MAX_CMD_TOKENS", "parse_activate_cmd"]


_SPLIT = re.compile(r"[,;\s]+")


#: default limits of one activate_cmd (the controller's ``activate_cmd_max_length`` / ``_max_tokens``)
MAX_CMD_LENGTH = 4096
MAX_CMD_TOKENS = 256


def parse_activate_cmd(cmd: str, groups: Sequence[str], max_length: int | None = None,
                       max_tokens: int | None = None) -> tuple[list[tuple[str, list[str]]], str]:
    """Parse an activate_cmd string into operations.

    Tokens are separated by ``,``, ``;`` or white space: ``+name`` activates
    (and resets the group's start time), ``-name`` deactivates, ``-prefix*``
    deactivates every group whose name starts with prefix. Names may omit the
    leading ``global.``. A command longer than ``max_length`` characters or with
    more than ``max_tokens`` tokens is refused whole (None: no limit).

    Returns:
        (ops, error): ops is a list of ("+"|"-", [group, ...]); error is "" when
        the whole command is valid, else the reason (and ops must not be applied).
    """
    ops: list[tuple[str, list[str]]] = []
    if not isinstance(cmd, str):
        return [], f"command must be a string, got {type(cmd).__name__}"
    if max_length is not None and len(cmd) > max_length:
        return [], f"command too long: {len(cmd)} characters (limit {max_length})"
    tokens = [tok for tok in _SPLIT.split(cmd.strip()) if tok]
    if max_tokens is not None and len(tokens) > max_tokens:
        return [], f"command has too many tokens: {len(tokens)} (limit {max_tokens})"
    known = set(groups)

    def full(name: str) -> str:
        return name if name == "global" or name.startswith("global.") else "global." + name
    for tok in tokens:
        sign, name = tok[0], tok[1:]
        if sign not in "+-":
            return [], f"bad token '{tok}': must start with '+' or '-'"
        if not name:
            return [], f"bad token '{tok}': no group name"
        if name.endswith("*"):
            if sign == "+" or "*" in name[:-1]:
                return [], f"bad token '{tok}': a trailing '*' is only allowed with '-'"
            prefix = name[:-1]
            cands = [group for group in groups
                     if group != "global" and (group.startswith(prefix) or group.startswith(full(prefix)))]
            ops.append(("-", cands))
            continue
        if "*" in name:
            return [], f"bad token '{tok}': '*' only at the end"
        group = full(name)
        if group not in known:
            return [], f"unknown group '{name}' in '{tok}'"
        if group == "global":
            if sign == "-":
                return [], "group 'global' is always active"
            continue
        ops.append((sign, [group]))
    return ops, ""


@dataclasses.dataclass(frozen=True)
class GroupSwitch:
    """A validated activate_cmd, prepared for the cycle (``TaskSolver.prepare_switch``).

    One entry per group, whatever the command's length: repeated tokens collapse
    and, per group, the last token wins (``+a -a`` leaves a off). Applying it
    (``TaskSolver.apply_switch``) is a fixed number of array operations over the
    task's groups, latches and monitors, plus one evaluation when a group with
    latches is (re)activated.

    Attributes:
        activate: per group: (re)activated (start time and latches reset, monitors disarmed).
        deactivate: per group: switched off.
        latches: per latch: refreshed (its group is activated).
        monitors: per monitor: disarmed (its group is activated).
        command: the command it came from (for logs).
    """

    activate: np.ndarray
    deactivate: np.ndarray
    latches: np.ndarray
    monitors: np.ndarray
    command: str = ""

    @property
    def empty(self) -> bool:
        return not (self.activate.any() or self.deactivate.any())
