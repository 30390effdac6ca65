"""EtaslController: runs one eTaSL-style task (TaskSolver) per control cycle.

The original's "controller plugin wrapper" (thesis 5.3), with switches that
never stop the controller: monitor-triggered group switches are applied by
the engine inside the cycle in which the monitor fires (the next cycle's QP
uses the new groups); ``activate_cmd`` requests are parsed, validated and
prepared (``GroupSwitch``: one entry per group, repeated tokens collapsed) in
the service thread; the next cycle applies the prepared switch, whose work
depends on the task's groups, not on the command's length. Requests arriving
within one cycle merge into one switch (per group, the later token wins).

:ROS Parameters: (under ``<name>/``; the thesis's smach_peg.yaml loads unchanged)
    ``type`` (str): ``etasl_ros_control/EtaslController`` (alias ``etasl_ros_controllers/EtaslController``).
    ``joints`` (list[str], default: every joint of the hardware's command interface, in its order):
        robot variables in this order.
    ``task_specification`` (str, required): task file, ``.lua`` (eTaSL Lua, docs/lua_tasks.md) or
        Python; ``$(find pkg)`` and paths relative to this package are resolved. Its load-time
        ``ctx:activate_cmd(...)`` groups are active from the start.
    ``input`` ({names: [...], types: [...]}, or ``all``: every input the task declares, with its
        engine type): subscribed at ``/<name>/<input>``; types
        Scalar (std_msgs/Float64), Vector (geometry_msgs/Point), Rotation (Quaternion),
        Frame (Pose), Twist, Wrench, WrenchStamped (geometry_msgs/WrenchStamped, e.g. the
        NetF/T stream), PoseStamped.
    ``output`` ({names: [...], types: [...]}, or ``all``): published at ``/<name>/<output>`` (same types).
    ``input_frames`` ({input: frame_id}): required header frame of stamped inputs.
    ``input_ranges`` ({input: max | [max_linear, max_angular]}): plausible range of an input's values
        (default per type: 1e3 m for positions, 1e4 N / 1e3 N m for wrenches, 1e9 for scalars; see
        task/values.py); a value outside it is a bad input (fault rule).
    ``solver`` (dict): SolverConfig fields (backend, reg [1e-4], K [4.0], controller, ...);
        ``backend``/``reg``/``K``/``controller`` are also accepted at top level.
    ``fault_cycles`` (int, default 25): cycles a fault may persist before the controller aborts.
    ``activate_cmd_max_length`` (int, default 4096) / ``activate_cmd_max_tokens`` (int, default 256):
        longer commands are refused whole (``ok`` false, the reason logged).
    ``input_max_age`` (float [s] or {input: s}, default 0 = off): age (ROS time) after which an
        input is stale; a never-received input counts from the start. A stamped input (PoseStamped,
        WrenchStamped) whose header stamp is older than it is a bad input.
    ``input_future_tolerance`` (float [s], default 0.1): a stamped input whose stamp is further
        ahead of ROS time is a bad input (fault rule); a zero stamp ("no stamp") is accepted,
        counted (``unstamped_inputs``) and WARNed once per input.
    ``output_decimation`` (int, default 1): publish outputs every n-th cycle.
    ``tool_speed_limit`` (float [m/s], default 0 = off) and ``tool_link`` (str, default: ``tool0`` if the
        URDF has it, else its leaf with the most movable joints):
        in-QP Cartesian speed limit of the tool origin, per base axis (|v_i| <= limit/sqrt(3),
        so |v| <= limit; e.g. 0.25 as KUKA T1).
    ``base_link`` (str, default '' = the URDF root): base frame of the speed limit.
    ``task_parameters`` (dict, default {}): extra globals of the task file; ``tool_link`` and
        ``base_link`` (when given) are passed too, so one task file serves any robot.
    ``command_interface`` (str, default velocity): ``velocity`` or ``position`` (integrates qdot).
    ``init_horizon`` [s] (10), ``init_tol`` (1e-4): feature-variable initialisation.
    ``lua_unsafe`` (bool, default false): give a Lua task file os, io, loadfile, dofile,
        package.loadlib and C modules (a WARN says so); without it they are absent.
    ``task_load_timeout`` (float [s], default 10): bound on the task file's Lua execution (code
        generation and compiling not counted); past it the load fails with
        ``file:line: task load took longer than 10 s`` (the controller aborts, the node stays up).

:ROS API: (relative to ``/<name>/``)
    ``activate_cmd`` (etasl_ros_control/Command): ``ok`` is true when the command parsed
        and was queued (applied at the next cycle boundary), false otherwise (nothing changes;
        too long, a bad token, an unknown group).
    ``e_event`` (std_msgs/String): per monitor fire (task/monitors.py): ``exit`` monitors publish
        ``exit`` and then their argument (the activate_cmd they applied), ``activate`` monitors
        nothing, other action names their name and then their argument; faults as ``error: <reason>``.
    ``active_groups`` (std_msgs/String, latched): space-separated active groups, on change.
    ``stop`` / ``resume`` (std_srvs/Trigger): brake to a standstill within the acceleration
        limits and hold / continue the task.

Fault rule: a bad input (NaN/inf, wrong frame, not a rotation) keeps its last good value
and is counted; if the latest value of an input stays bad for ``fault_cycles`` cycles, an
input goes stale, the solver fails ``fault_cycles`` times in a row, or the task did not
load, the controller aborts (the loop brakes its joints) and reports ``error: <reason>`` on
e_event, once; its services keep answering; a new start (switch_controller) restarts it.
"""
from __future__ import annotations

import collections
import dataclasses
import logging
import math
import os
import re
import threading
from typing import Any, Mapping, Optional

import numpy as np

from ..exceptions import EtaslError, InputError, TaskDefinitionError
from ..paths import PACKAGE_DIR, package_path
from .controller_base import RUNNING, ControllerBase, ControllerEnv
from .hardware_interface import POSITION_JOINT_INTERFACE, VELOCITY_JOINT_INTERFACE, RobotHW
from .ros_messages import future_tolerance

log = logging.getLogger(__name__)

INPUT_TYPES = ("Scalar", "Vector", "Rotation", "Frame", "Twist", "Wrench", "WrenchStamped", "PoseStamped")
ENGINE_TYPE = {"WrenchStamped": "Wrench", "PoseStamped": "Frame"}
OUTPUT_TYPES = ("Scalar", "Vector", "Rotation", "Frame", "Twist", "Wrench")


def resolve_path(path: str) -> str:
    """``$(find pkg)/x`` (rospkg), absolute, or relative to this package."""
    m = re.match(r"\$\(find ([^)]+)\)(.*)", path)
    if m:
        if m.group(1) == "etasl_ros_control":
            base = PACKAGE_DIR
        else:
            import rospkg
            try:
                base = rospkg.RosPack().get_path(m.group(1))
            except rospkg.ResourceNotFound:
                raise EtaslError(f"$(find {m.group(1)}): package '{m.group(1)}' not found on ROS_PACKAGE_PATH "
                                 "(add its workspace or folder to ROS_PACKAGE_PATH)") from None
        return base + m.group(2)
    if os.path.isabs(path) or os.path.exists(path):
        return path
    return package_path(path)


@dataclasses.dataclass
class _Input:
    name: str
    type: str          # ROS-side type (WrenchStamped allowed)
    frame: Optional[str]
    max_age: float
    seq: int = 0       # bumped by the subscriber thread after ``latest`` is set
    latest: tuple = (None, "")   # (value, error) of the newest message, replaced atomically
    error: str = ""
    seen_seq: int = 0
    received_at: float = -1.0
    bad_cycles: int = 0
    bad_count: int = 0


class EtaslController(ControllerBase):
    """See the module docstring for parameters and ROS API."""

    def init(self, hw: RobotHW, params: Mapping[str, Any], env: ControllerEnv) -> bool:
        name = self.name
        task = params.get("task_specification")
        if not isinstance(task, str) or not task:
            raise EtaslError(f"{name}/task_specification must be a task file path, got {task!r}")
        joints = self._claim_joints(hw, params)
        self._hw = hw
        self.env = env
        self.fault_cycles = self._int_param(params, "fault_cycles", 25, 1)
        from ..solver import MAX_CMD_LENGTH, MAX_CMD_TOKENS
        self.cmd_max_length = self._int_param(params, "activate_cmd_max_length", MAX_CMD_LENGTH, 1)
        self.cmd_max_tokens = self._int_param(params, "activate_cmd_max_tokens", MAX_CMD_TOKENS, 1)
        self.output_decimation = self._int_param(params, "output_decimation", 1, 1)
        # "all": every input / output the task declares (a launch file that does not know the task's names)
        self._io_all = {k: params.get(k) == "all" for k in ("input", "output")}
        self._in_specs = [] if self._io_all["input"] else self._io_specs(params, "input", INPUT_TYPES)
        self._out_specs = [] if self._io_all["output"] else self._io_specs(params, "output", OUTPUT_TYPES)
        age, frames = self._input_params(params)
        cfg = self._solver_config(params)
        self._tool_and_task_params(params, env)
        self.lua_unsafe, self.task_load_timeout = self._load_params(params)
        self.init_horizon = self._float_param(params, "init_horizon", 10.0, "s")
        self.init_tol = self._float_param(params, "init_tol", 1e-4, "")
        limits = env.limits.subset(joints) if env.limits is not None else None
        if limits is None:
            raise EtaslError(f"{name}: no joint limits available (the control node provides them)")
        self._limits = limits
        self._init_state(len(joints))
        self._ros = None
        try:
            self._build_solver(resolve_path(task), env.robot_description, cfg)
        except TaskDefinitionError as e:
            self._fault = f"task load failed: {e}"
        except EtaslError:
            raise
        except Exception as e:  # noqa: BLE001 - a task failing at compile time is a fault too
            self._fault = f"task load failed: {type(e).__name__}: {e}"
        if self._fault:
            log.error("controller '%s': %s", name, self._fault)
        elif self._io_all["input"] or self._io_all["output"]:
            s = self.solver
            if self._io_all["input"]:
                self._in_specs = [(n, t) for n, t in s.input_types.items() if not n.startswith("_")]
            if self._io_all["output"]:
                self._out_specs = [(n, t) for n, t in s.output_types.items() if not n.startswith("_")]
        self._inputs: dict[str, _Input] = {}
        for n, t in self._in_specs:
            a = age.get(n, 0.0) if isinstance(age, Mapping) else age
            self._inputs[n] = _Input(n, t, frames.get(n), float(a))
        if env.ros:
            from .etasl_ros import EtaslRos      # rospy only where the controller runs in a ROS node
            self._ros = EtaslRos(self)
            if self._fault:
                import rospy
                rospy.logerr("controller '%s': %s", name, self._fault)   # on rosout, with the file:line
                self._ros.event("error: " + self._fault)
        return True

    def _claim_joints(self, hw: RobotHW, params: Mapping[str, Any]) -> list[str]:
        """command_interface and joints (default: every joint of the hardware), checked and claimed."""
        name = self.name
        iface_name = params.get("command_interface", "velocity")
        if iface_name not in ("velocity", "position"):
            raise EtaslError(f"{name}/command_interface must be 'velocity' or 'position', got {iface_name!r}")
        self.iface = VELOCITY_JOINT_INTERFACE if iface_name == "velocity" else POSITION_JOINT_INTERFACE
        iface = hw.get(self.iface)
        joints = params.get("joints")
        if joints is None:
            joints = list(iface.resources)       # a robot-agnostic config: every joint the hardware has
        if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
            raise EtaslError(f"{name}/joints must be a non-empty list of joint names, got {joints!r}")
        self._idx = iface.indices(joints)
        self._cmd = iface.command
        self.claimed = [(self.iface, list(joints))]
        self.joints = list(joints)
        return joints

    def _input_params(self, params: Mapping[str, Any]) -> tuple[Any, Mapping[str, str]]:
        """input_future_tolerance and input_ranges (set), input_max_age and input_frames (returned), checked."""
        name = self.name
        age = params.get("input_max_age", 0.0)
        try:
            self.input_future_tolerance = future_tolerance(params.get("input_future_tolerance"), name)
        except InputError as e:
            raise EtaslError(str(e)) from None
        self._input_ranges = params.get("input_ranges", {}) or {}
        if not isinstance(self._input_ranges, Mapping):
            raise EtaslError(f"{name}/input_ranges must map input names to a number or [linear, angular], "
                             f"got {self._input_ranges!r}")
        frames = params.get("input_frames", {}) or {}
        if not isinstance(frames, Mapping) or not all(isinstance(v, str) for v in frames.values()):
            raise EtaslError(f"{name}/input_frames must map input names to frame ids, got {frames!r}")
        for a in (age.values() if isinstance(age, Mapping) else [age]):
            if isinstance(a, bool) or not isinstance(a, (int, float)) or a < 0:
                raise EtaslError(f"{name}/input_max_age must be >= 0 s (number or per-input map), got {a!r}")
        return age, frames

    def _tool_and_task_params(self, params: Mapping[str, Any], env: ControllerEnv) -> None:
        """tool_speed_limit, tool_link, base_link and the task file's globals (task_parameters), checked."""
        self.tool_speed_limit = self._float_param(params, "tool_speed_limit", 0.0, "m/s")
        self.tool_link = str(params.get("tool_link", "") or "")
        if not self.tool_link:
            self.tool_link = self._default_tool_link(env.robot_description)
        self.base_link = str(params.get("base_link", "") or "")
        tp = params.get("task_parameters", {}) or {}
        if not isinstance(tp, Mapping) or not all(isinstance(k, str) and k.isidentifier() for k in tp):
            raise EtaslError(f"{self.name}/task_parameters must map names to values, got {tp!r}")
        self.task_parameters = dict(tp)
        for k in ("tool_link", "base_link"):     # only when given: a task file keeps its own defaults
            if params.get(k):
                self.task_parameters.setdefault(k, str(params[k]))

    def _init_state(self, n: int) -> None:
        """Counters, the switch queue and the cycle state of a freshly initialised controller (n joints)."""
        self.stats: dict[str, Any] = {"cycles": 0, "inputs_received": 0, "bad_inputs": 0, "solver_failures": 0, "relaxed": 0,
                                      "events": 0, "activate_cmds": 0, "monitor_switches": 0,
                                      "monitor_switch_cycles_max": 0, "holds": 0, "unstamped_inputs": 0}
        #: the prepared switch for the next cycle (at most one entry: requests merge into it)
        self._switches: collections.deque = collections.deque()
        self._lock = threading.Lock()
        self._hold = False
        self._fault = ""
        self._reported = ""
        self._fail_run = 0
        self.solver = None
        self._q = np.zeros(n)
        self._qcmd = np.zeros(n)
        self._pending_switch_version = -1
        self._fire_cycle = -1
        self._cycle = 0
        self.qp_groups_version = 0
        self.event_log: collections.deque = collections.deque(maxlen=1000)  # (cycle, payload)

    # -- parameters ---------------------------------------------------------------
    @staticmethod
    def _default_tool_link(urdf: Optional[str]) -> str:
        """``tool0`` if the URDF has it, else its leaf with the most movable joints (kinematics.chain)."""
        if not urdf:
            return "tool0"
        from ..kinematics.chain import tool_link_of
        try:
            return tool_link_of(urdf)
        except EtaslError:
            return "tool0"          # a URDF that does not parse fails the task load with its own message
    def _int_param(self, params, key, default, minimum) -> int:
        v = params.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise EtaslError(f"{self.name}/{key} must be an integer >= {minimum}, got {v!r}")
        return v

    def _float_param(self, params, key, default, unit) -> float:
        """A finite number >= 0 (None or 0 from YAML: the default for tool_speed_limit's 'off')."""
        v = params.get(key, default)
        v = default if v is None else v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (0 <= v < float("inf")):
            raise EtaslError(f"{self.name}/{key} must be a number >= 0{' ' + unit if unit else ''}, got {v!r}")
        return float(v)

    def _io_specs(self, params, key, valid) -> list[tuple[str, str]]:
        spec = params.get(key) or {}
        if not isinstance(spec, Mapping):
            raise EtaslError(f"{self.name}/{key} must be {{names: [...], types: [...]}}, got {spec!r}")
        names, types = spec.get("names", []) or [], spec.get("types", []) or []
        if not isinstance(names, list) or not isinstance(types, list) or len(names) != len(types):
            raise EtaslError(f"{self.name}/{key}: names and types must be lists of equal length, "
                             f"got {names!r} and {types!r}")
        bad = [n for n in names if not isinstance(n, str) or not n]
        if bad or len(set(names)) != len(names):
            raise EtaslError(f"{self.name}/{key}/names must be distinct non-empty strings, got {names!r}")
        for n, t in zip(names, types):
            if t not in valid:
                raise EtaslError(f"{self.name}/{key}: '{n}' has type {t!r}; valid: {', '.join(valid)}")
        return list(zip(names, types))

    def _load_params(self, params: Mapping[str, Any]) -> tuple[bool, float]:
        """``lua_unsafe`` (bool, WARN when true) and ``task_load_timeout`` (> 0 s), checked."""
        unsafe = params.get("lua_unsafe", False)
        if not isinstance(unsafe, bool):
            raise EtaslError(f"{self.name}/lua_unsafe must be true or false, got {unsafe!r}")
        timeout = params.get("task_load_timeout", 10.0)
        if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
            raise EtaslError(f"{self.name}/task_load_timeout must be a number > 0 [s], got {timeout!r}")
        if unsafe:
            log.warning("controller '%s': lua_unsafe: its Lua task file runs with os, io, loadfile, dofile, "
                        "package.loadlib and C modules", self.name)
        return unsafe, float(timeout)

    def _solver_config(self, params):
        from ..solver import SolverConfig
        fields = {f.name for f in dataclasses.fields(SolverConfig)}
        solver = params.get("solver", {}) or {}
        if not isinstance(solver, Mapping):
            raise EtaslError(f"{self.name}/solver must map SolverConfig fields to values, got {solver!r}")
        kw = dict(solver)
        for k in ("backend", "reg", "K", "controller"):
            if k in params:
                kw.setdefault(k, params[k])
        unknown = set(kw) - fields
        if unknown:
            raise EtaslError(f"{self.name}/solver: unknown keys {sorted(unknown)}; valid: {sorted(fields)}")
        defaults = SolverConfig()
        for k, v in kw.items():     # each value of the default's kind: a YAML typo must not reach the compile
            d = getattr(defaults, k)
            number = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)   # noqa: E731
            if (number(d) and not number(v)) or (isinstance(d, (str, bool)) and type(v) is not type(d)):
                raise EtaslError(f"{self.name}/solver/{k} must be a {type(d).__name__} like {d!r}, got {v!r}")
        return SolverConfig(**kw)

    def _build_solver(self, path: str, urdf: Optional[str], cfg) -> None:
        from ..solver import TaskSolver
        from ..task import TaskContext
        from ..taskfile import load_task_file
        ctx = TaskContext(self.joints, robot_description=urdf, name=self.name)
        load_task_file(ctx, path, read_param=self._read_param, warn=lambda m: log.warning("%s: %s", self.name, m),
                       lua_unsafe=self.lua_unsafe, task_load_timeout=float(self.task_load_timeout),
                       **self.task_parameters)   # .lua: eTaSL Lua (sandboxed unless lua_unsafe)
        self._speed_rows = None
        if self.tool_speed_limit > 0:
            self._add_speed_limit(ctx)
        solver = TaskSolver(ctx, self._limits, dt=self.env.period, config=cfg)
        for n, t in self._in_specs:
            et = ENGINE_TYPE.get(t, t)
            have = solver.input_types.get(n)
            if have is None:
                raise EtaslError(f"{self.name}/input: task has no input '{n}'; task inputs: "
                                 f"{', '.join(solver.input_types) or '(none)'}")
            if have != et:
                raise EtaslError(f"{self.name}/input: '{n}' is a {have} in the task, configured as {t}")
        for n, r in self._input_ranges.items():
            vals = list(r) if isinstance(r, (list, tuple)) else [r]
            try:
                if not 1 <= len(vals) <= 2:
                    raise InputError(f"expected a number or [linear, angular], got {r!r}")
                solver.set_input_range(n, *vals)
            except InputError as e:
                raise EtaslError(f"{self.name}/input_ranges: {e}") from None
        for n, t in self._out_specs:
            have = solver.output_types.get(n)
            if have is None:
                raise EtaslError(f"{self.name}/output: task has no output '{n}'; task outputs: "
                                 f"{', '.join(solver.output_types) or '(none)'}")
            if have != t:
                raise EtaslError(f"{self.name}/output: '{n}' is a {have} in the task, configured as {t}")
        for cmd in ctx.initial_commands:       # the task's load-time ctx:activate_cmd(...)
            ok, err = solver.activate_cmd(cmd)
            if not ok:
                raise TaskDefinitionError(f"{path}: activate_cmd '{cmd}': {err}")
        self.solver = solver

    def _read_param(self, name: str) -> Optional[str]:
        """A ROS parameter for a Lua task's ``UrdfExpr:readFromParam`` (None without ROS)."""
        if not self.env.ros:
            return None
        import rospy
        v = rospy.get_param(name, None)
        return v if isinstance(v, str) else None

    def _add_speed_limit(self, ctx) -> None:
        """Hard rows |d p_i/dt| <= v/sqrt(3) on the tool origin (base frame), in the QP.

        Uses per-cycle inputs ``_tool_lo``/``_tool_hi`` = p(previous cycle) -/+ v/K_s with
        K_s = 1: the row's bounds become K_s*(lo - p) = -v/sqrt(3) (up to one cycle's motion).
        """
        from ..expressions import origin
        p = origin(ctx.robot().frame(self.tool_link, self.base_link or None))
        lo = ctx.create_input("_tool_lo", "Vector")
        hi = ctx.create_input("_tool_hi", "Vector")
        from ..expressions import coord_x, coord_y, coord_z
        for c in (coord_x, coord_y, coord_z):
            ctx.constraint(name=f"_tool_speed_{c.__name__[-1]}", expr=c(p), target_lower=c(lo),
                           target_upper=c(hi), K=1.0, priority=1)
        ctx.output("_tool_position", p)
        self._speed_rows = self.tool_speed_limit / math.sqrt(3.0)

    # -- services (any thread) ------------------------------------------------------
    def request_activate(self, cmd: str) -> tuple[bool, str]:
        """Parse, validate and prepare ``cmd`` (this thread); queue the switch for the next cycle
        boundary, or apply it when the controller is not running."""
        s = self.solver
        if s is None:
            return False, self._fault or "no task"
        sw, err = s.prepare_switch(cmd, self.cmd_max_length, self.cmd_max_tokens)
        if sw is None:
            return False, err
        with self._lock:             # serialises requests; the loop never takes this lock
            self.stats["activate_cmds"] += 1
            if self.state == RUNNING:
                try:                 # not yet applied by the loop: merge (deque pop/append are atomic)
                    sw = s.merge_switches(self._switches.pop(), sw)
                except IndexError:
                    pass
                self._switches.append(sw)
            else:
                s.apply_switch(sw)
                self._publish_groups()
        return True, ""

    def pending_switch(self):
        """The prepared switch the next cycle applies (None if none): for tests and diagnostics."""
        try:
            return self._switches[0]
        except IndexError:
            return None

    def _apply_pending_switch(self) -> None:
        try:
            sw = self._switches.pop()
        except IndexError:
            return
        self.solver.apply_switch(sw)

    def hold(self, on: bool) -> None:
        """Brake to a standstill within acceleration limits and hold (True) / continue (False)."""
        self._hold = bool(on)
        if on:
            self.stats["holds"] += 1

    # -- lifecycle (loop thread) ------------------------------------------------------
    def _positions(self) -> np.ndarray:
        np.take(self._hw.position, self._idx, out=self._q)
        return self._q

    def starting(self, time: float) -> None:
        self._reported = ""
        if self.solver is None:
            self._abort(time, self._fault or "no task")
            return
        with self._lock:
            q = self._positions()
            self._qcmd[:] = q
            self._fail_run = 0
            self._hold = False
            for inp in self._inputs.values():
                inp.bad_cycles = 0
                inp.received_at = time
            self._start_time = time
            self._drain_inputs(time)
            self.solver.start(q, time, init_horizon=self.init_horizon, init_tol=self.init_tol)
            # the previous command of the QP's acceleration rows is the joints' velocity now: a controller
            # started while another one moved the robot (switch_controller) continues within the limits
            v = np.asarray(self._hw.velocity, dtype=float)[self._idx]
            if np.all(np.isfinite(v)):
                self.solver.reset(prev_qdot=v)
            self._apply_pending_switch()
        self._publish_groups()

    def _abort(self, time: float, reason: str) -> None:
        self._fault = reason
        self._report_fault(reason)
        self.abort_request(time, reason)

    def _report_fault(self, reason: str) -> None:
        """Log and publish ``error: <reason>`` once per reason (off the real-time path)."""
        if self._reported != reason:
            self._reported = reason
            self.env.post(log.error, "controller '%s': %s; aborting", self.name, reason)
            if self._ros is not None:
                self.env.post(self._ros.event, "error: " + reason)

    def aborting(self, time: float) -> None:
        # aborted from outside (the manager: e.g. the hardware was lost): reported like an own fault
        if self.abort_reason:
            self._fault = self.abort_reason
            self._report_fault(self.abort_reason)

    def on_hardware_event(self, time: float, text: str) -> None:
        """A hardware event (e.g. ``hardware: reconnected``) on e_event (loop thread)."""
        self.event_log.append((self._cycle, text))
        if self._ros is not None:
            self.env.post(self._ros.event, text)

    def _drain_inputs(self, time: float) -> str:
        """Apply new input values; return a fault reason ("" if none)."""
        s = self.solver
        fault = ""
        for inp in self._inputs.values():
            if inp.seq != inp.seen_seq:
                inp.seen_seq = inp.seq
                inp.received_at = time
                value, err = inp.latest
                if not err:
                    try:
                        s.set_input(inp.name, value)
                    except InputError as e:
                        # the fault reason names the input once: keep the error without its "input 'x': "
                        err = str(e).removeprefix(f"input '{inp.name}': ")
                if err:
                    inp.bad_count += 1
                    self.stats["bad_inputs"] += 1
                    inp.error = err
                    inp.bad_cycles += 1
                else:
                    inp.bad_cycles = 0
                    self.stats["inputs_received"] += 1
            elif inp.bad_cycles:
                inp.bad_cycles += 1
            if inp.bad_cycles >= self.fault_cycles and not fault:
                fault = f"input '{inp.name}': {inp.error} (for {inp.bad_cycles} cycles)"
            if inp.max_age > 0 and not fault and time - inp.received_at > inp.max_age:
                fault = f"input '{inp.name}' stale: no message for {time - inp.received_at:.3f} s " \
                        f"(max age {inp.max_age} s)"
        return fault

    def update(self, time: float, period: float) -> None:
        s = self.solver
        self._cycle += 1
        self.stats["cycles"] += 1
        q = self._positions()
        if getattr(self._hw, "reconnected", False):
            s.reset()
        fault = self._drain_inputs(time)
        if fault:
            s.brake_step(q)
            self._write(s.qdot, period)
            self._abort(time, fault)
            return
        if self._switches:
            self._apply_pending_switch()
        if self._speed_rows is not None:
            p = s.ev.out[s.layout.output_slices["_tool_position"][1]]
            v = self._speed_rows
            s.set_input("_tool_lo", p - v)
            s.set_input("_tool_hi", p + v)
        if self._hold:
            s.brake_step(q)
            self._write(s.qdot, period)
            return
        version = s.groups_version
        self.qp_groups_version = version
        if self._pending_switch_version >= 0 and version >= self._pending_switch_version:
            n = self._cycle - self._fire_cycle
            self.stats["monitor_switch_cycles_max"] = max(self.stats["monitor_switch_cycles_max"], n)
            self._pending_switch_version = -1
        sent = getattr(self._hw, "last_command_velocity", None)
        if sent is not None and self.iface == VELOCITY_JOINT_INTERFACE:
            # the driver may have braked on its own in a late cycle: continue from what was sent
            s.qdot[:] = sent[self._idx]
        status = s.update(q, time)
        if status == 2:   # FAILED: qdot already brakes
            self.stats["solver_failures"] += 1
            self._fail_run += 1
            if self._fail_run >= self.fault_cycles:
                self._write(s.qdot, period)
                self._abort(time, f"solver: {s.last_error} ({self._fail_run} cycles)")
                return
        else:
            self._fail_run = 0
            if status == 1:
                self.stats["relaxed"] += 1
        self._write(s.qdot, period)
        if s.events:
            for e in s.events:
                self.stats["events"] += 1
                self.event_log.append((self._cycle, e))
                if self._ros is not None:
                    self.env.post(self._ros.event, e)
        if s.groups_version != version:
            self.stats["monitor_switches"] += 1
            self._fire_cycle = self._cycle
            self._pending_switch_version = s.groups_version
        if self._ros is not None:
            if s.groups_version != self._ros.groups_version:
                self._publish_groups()
            if self.output_decimation == 1 or self._cycle % self.output_decimation == 0:
                self._ros.snapshot_outputs()

    def _write(self, qdot: np.ndarray, period: float) -> None:
        if self.iface == VELOCITY_JOINT_INTERFACE:
            self._cmd[self._idx] = qdot
        else:
            self._qcmd += qdot * period
            self._cmd[self._idx] = self._qcmd

    def stopping(self, time: float) -> None:
        pass

    def _publish_groups(self) -> None:
        if self._ros is not None and self.solver is not None:
            s = self.solver
            self._ros.groups_version = s.groups_version
            self.env.post(self._ros.publish_groups, " ".join(s.active_groups))

    def shutdown(self) -> None:
        if self._ros is not None:
            self._ros.shutdown()
