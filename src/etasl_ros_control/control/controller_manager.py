"""ControllerManager: load/unload/switch/list with ros_control's semantics (ROS-free).

Service threads call ``load_controller``, ``unload_controller``,
``switch_controller``, ``list_controllers``; the real-time loop calls
``update(time, period)``, which updates the running controllers and then
applies a pending switch (stop, hardware ``do_switch``, start), all between
two updates, as ros_control's ``manageSwitch`` does.

Switch semantics (ros_control noetic, see interfaces.md):

* strictness 0 warns and is taken as BEST_EFFORT; only STRICT (2) is strict.
* an unknown controller, stopping a controller that is not running, or
  starting one that is already running fails the switch when STRICT and is
  skipped when BEST_EFFORT;
* a resource claimed twice among the controllers that would run, a running
  controller named in both lists, or ``hw.prepare_switch`` returning False
  fails the switch whatever the strictness.

Switches are serialised among themselves, but a switch waiting for the loop
(the robot not connected yet) does not block loading or listing controllers;
a controller named in a pending switch cannot be unloaded.

Hardware faults (``abort_running``, from the loop): every running controller
aborts with the reason, as a controller's own persistent fault does; it stays
aborted until started again (switch_controller). ``notify_hardware`` passes a
hardware event (e.g. ``hardware: reconnected``) to every controller that takes
it (``on_hardware_event(time, text)``).

Controllers are created by type name from a registry (aliases allowed, e.g.
the original's ``etasl_ros_controllers/EtaslController``); their parameters
come from ``param_source(name)`` (the ROS parameter server in the node).
"""
from __future__ import annotations

import dataclasses
import importlib
import logging
import threading
import time as _time
from typing import Any, Callable, Mapping, Optional, Sequence

from ..exceptions import EtaslError
from .controller_base import RUNNING, ControllerBase, ControllerEnv
from .hardware_interface import JOINT_STATE_INTERFACE, RobotHW

log = logging.getLogger(__name__)

BEST_EFFORT = 1
STRICT = 2

#: interfaces whose handles are read-only, hence claim no resources (as in ros_control)
NON_CLAIMING_INTERFACES = frozenset({JOINT_STATE_INTERFACE})


@dataclasses.dataclass
class ControllerType:
    """One registered controller type."""

    name: str
    factory: Callable[[], ControllerBase] | str  # class or "module:Class" (imported lazily)
    base_class: str = "controller_interface::ControllerBase"

    def create(self) -> ControllerBase:
        f = self.factory
        if isinstance(f, str):
            mod, _, cls = f.partition(":")
            f = getattr(importlib.import_module(mod), cls)
        return f()


class ControllerRegistry:
    """Type name -> factory; aliases resolve to a canonical name."""

    def __init__(self) -> None:
        self.types: dict[str, ControllerType] = {}
        self.aliases: dict[str, str] = {}

    def register(self, name: str, factory, base_class: str = "controller_interface::ControllerBase",
                 aliases: Sequence[str] = ()) -> None:
        self.types[name] = ControllerType(name, factory, base_class)
        for a in aliases:
            self.aliases[a] = name

    def resolve(self, name: str) -> ControllerType:
        canonical = self.aliases.get(name, name)
        try:
            return self.types[canonical]
        except KeyError:
            raise EtaslError(f"unknown controller type '{name}'; known: "
                             f"{', '.join(sorted(self.types) + sorted(self.aliases))}") from None

    def listing(self) -> tuple[list[str], list[str]]:
        """(types, base_classes) as list_controller_types returns them (aliases included)."""
        types, bases = [], []
        for n, t in sorted(self.types.items()):
            types.append(n)
            bases.append(t.base_class)
        for a, n in sorted(self.aliases.items()):
            types.append(a)
            bases.append(self.types[n].base_class)
        return types, bases


def default_registry() -> ControllerRegistry:
    """The stack's controller types (imported on first load)."""
    reg = ControllerRegistry()
    reg.register("joint_state_controller/JointStateController",
                 "etasl_ros_control.control.joint_state_controller:JointStateController")
    reg.register("etasl_ros_control/EtaslController",
                 "etasl_ros_control.control.etasl_controller:EtaslController",
                 aliases=("etasl_ros_controllers/EtaslController",))
    return reg


@dataclasses.dataclass
class ControllerInfo:
    """One list_controllers entry."""

    name: str
    state: str
    type: str
    claimed_resources: list[tuple[str, list[str]]]


class _SwitchRequest:
    def __init__(self, start: list[ControllerBase], stop: list[ControllerBase],
                 start_names: list[str], stop_names: list[str]):
        self.start = start
        self.stop = stop
        self.start_names = start_names
        self.stop_names = stop_names
        self.done = threading.Event()


class ControllerManager:
    """Owns the loaded controllers of one RobotHW.

    Args:
        hw: the robot.
        param_source: name -> parameter mapping of that controller (None if absent).
        env: passed to every controller's ``init``.
        registry: controller types (default: :func:`default_registry`).
        loop_alive_s: when no ``update`` ran for this long [s, monotonic], a
            switch is applied by the calling thread instead (robot silent,
            loop not started, ROS-free tests).
    """

    def __init__(self, hw: RobotHW, param_source: Callable[[str], Optional[Mapping[str, Any]]],
                 env: Optional[ControllerEnv] = None, registry: Optional[ControllerRegistry] = None,
                 loop_alive_s: float = 0.25):
        self.hw = hw
        self.param_source = param_source
        self.env = env or ControllerEnv()
        self.registry = registry or default_registry()
        self.loop_alive_s = loop_alive_s
        self._controllers: dict[str, ControllerBase] = {}
        self._rt_list: tuple[ControllerBase, ...] = ()   # replaced atomically, read by the loop
        self._lock = threading.RLock()       # non-real-time: the controller table (load/unload/validate)
        self._switch_lock = threading.RLock()  # one switch at a time (held while it waits for the loop)
        self._rt_lock = threading.Lock()     # held by update() and by a direct switch
        self._pending: Optional[_SwitchRequest] = None
        self._last_update = -1e9
        self._now = 0.0
        self.update_count = 0
        #: apply a switch in the calling thread when the loop is not running (False: wait for it)
        self.direct_switch = True
        self.last_error = ""
        self.switch_count = 0
        #: bumped whenever the running set changed (switch, abort): the loop re-mirrors the claims
        self.claims_version = 0
        self._claims_dirty = False

    # -- queries ------------------------------------------------------------
    def get(self, name: str) -> Optional[ControllerBase]:
        return self._controllers.get(name)

    @property
    def controllers(self) -> list[ControllerBase]:
        return list(self._rt_list)

    def list_controllers(self) -> list[ControllerInfo]:
        return [ControllerInfo(c.name, c.state, c.type_name, [(i, list(j)) for i, j in c.claimed])
                for c in self._rt_list]

    def list_controller_types(self) -> tuple[list[str], list[str]]:
        return self.registry.listing()

    def _fail(self, msg: str) -> bool:
        self.last_error = msg
        log.error("%s", msg)
        return False

    # -- load / unload ----------------------------------------------------
    def load_controller(self, name: str) -> bool:
        """Construct and init controller ``name`` from its parameters; False (logged) on error."""
        with self._lock:
            if name in self._controllers:
                return self._fail(f"a controller named '{name}' was already loaded")
            params = self.param_source(name)
            if not isinstance(params, Mapping):
                return self._fail(f"could not load controller '{name}': no parameters "
                                  f"(expected a mapping with 'type' at '{name}')")
            type_name = params.get("type")
            if not isinstance(type_name, str):
                return self._fail(f"could not load controller '{name}': parameter '{name}/type' missing")
            try:
                ctype = self.registry.resolve(type_name)
                ctrl = ctype.create()
                ok = ctrl.init_request(self.hw, params, self.env, name, type_name)
            except EtaslError as e:
                return self._fail(f"could not load controller '{name}': {e}")
            except Exception as e:  # noqa: BLE001 - report, do not crash the node
                log.exception("controller '%s' init raised", name)
                return self._fail(f"could not load controller '{name}': {type(e).__name__}: {e}")
            if not ok:
                return self._fail(f"initializing controller '{name}' failed")
            for iface, joints in ctrl.claimed:
                hi = self.hw.get(iface)
                unknown = [j for j in joints if j not in hi.resources]
                if unknown:
                    ctrl.shutdown()
                    return self._fail(f"could not load controller '{name}': joints {unknown} not in "
                                      f"{iface}; hardware joints: {hi.resources}")
            self._controllers[name] = ctrl
            self._rt_list = tuple(self._controllers.values())
            log.info("loaded controller '%s' (%s)", name, type_name)
            return True

    def unload_controller(self, name: str) -> bool:
        with self._lock:
            ctrl = self._controllers.get(name)
            if ctrl is None:
                return self._fail(f"could not unload controller '{name}': not loaded")
            if ctrl.is_running:
                return self._fail(f"could not unload controller '{name}' since it is running")
            p = self._pending
            if p is not None and (name in p.start_names or name in p.stop_names):
                return self._fail(f"could not unload controller '{name}': a switch waiting for the loop names it")
            del self._controllers[name]
            self._rt_list = tuple(self._controllers.values())
            try:
                ctrl.shutdown()
            except Exception:  # noqa: BLE001
                log.exception("controller '%s' shutdown raised", name)
            return True

    def reload_controller_libraries(self, force_kill: bool) -> bool:
        """As ros_control: refuses while controllers are loaded unless ``force_kill``."""
        with self._switch_lock, self._lock:     # the switch lock first, as in switch_controller
            if self._controllers and not force_kill:
                return self._fail("controller libraries cannot be reloaded while controllers are loaded "
                                  "(use force_kill)")
            running = [c.name for c in self._rt_list if c.is_running]
            if running and not self.switch_controller([], running, STRICT):
                return False
            for n in list(self._controllers):
                self.unload_controller(n)
            return True

    # -- switch -------------------------------------------------------------
    def switch_controller(self, start: Sequence[str], stop: Sequence[str], strictness: int = STRICT,
                          start_asap: bool = False, timeout: float = 0.0) -> bool:
        """Validate, then have the loop apply the switch between two updates.

        Args:
            start, stop: controller names.
            strictness: BEST_EFFORT (1) or STRICT (2); 0 warns and means BEST_EFFORT.
            start_asap: accepted for compatibility (this hardware switches at once).
            timeout: [s] how long to wait for the loop to apply the switch; 0 = no limit.
        Returns:
            True when the switch was applied.
        """
        with self._switch_lock:
            req = self._validate_switch(start, stop, strictness)
            if not isinstance(req, _SwitchRequest):
                return req
            return self._wait_applied(req, timeout)

    def _validate_switch(self, start: Sequence[str], stop: Sequence[str], strictness: int):
        """The request to apply, or True (nothing to do) / False (refused, ``last_error`` says why)."""
        with self._lock:
            if strictness == 0:
                log.warning("to switch controllers you need to specify a strictness level of STRICT (%d) "
                            "or BEST_EFFORT (%d); defaulting to BEST_EFFORT", STRICT, BEST_EFFORT)
                strictness = BEST_EFFORT
            strict = strictness == STRICT
            start_set, stop_set = list(dict.fromkeys(start)), list(dict.fromkeys(stop))
            for n in start_set + stop_set:
                if n not in self._controllers:
                    if strict:
                        return self._fail(f"could not switch: controller '{n}' does not exist")
                    log.debug("switch: skipping unknown controller '%s'", n)
            start_set = [n for n in start_set if n in self._controllers]
            stop_set = [n for n in stop_set if n in self._controllers]
            for n in list(stop_set):
                c = self._controllers[n]
                if not c.is_running:
                    if strict:
                        return self._fail(f"could not stop controller '{n}' since it is not running")
                    stop_set.remove(n)
            for n in list(start_set):
                c = self._controllers[n]
                if c.is_running:
                    if n in stop_set:
                        return self._fail(f"could not switch: controller '{n}' is running and named in "
                                          f"both start and stop lists")
                    if strict:
                        return self._fail(f"controller '{n}' is already running")
                    start_set.remove(n)
            would_run = [c for c in self._rt_list
                         if (c.is_running and c.name not in stop_set) or c.name in start_set]
            conflict = self._check_conflict(would_run)
            if conflict:
                return self._fail(f"could not switch controllers due to a resource conflict: {conflict}")
            try:
                ok = self.hw.prepare_switch(start_set, stop_set)
            except Exception as e:  # noqa: BLE001
                ok = False
                log.error("prepare_switch raised %s", e)
            if not ok:
                return self._fail("could not switch controllers: the hardware interface refused the "
                                  "combination (prepare_switch)")
            if not start_set and not stop_set:
                return True
            return _SwitchRequest([self._controllers[n] for n in start_set],
                                  [self._controllers[n] for n in stop_set], start_set, stop_set)

    def _check_conflict(self, controllers: Sequence[ControllerBase]) -> str:
        owner: dict[str, str] = {}
        for c in controllers:
            for iface, joints in c.claimed:
                if iface in NON_CLAIMING_INTERFACES:
                    continue
                for j in joints:
                    if j in owner:
                        return f"resource '{j}' claimed by '{owner[j]}' and '{c.name}'"
                    owner[j] = c.name
        return ""

    def _loop_alive(self) -> bool:
        return _time.monotonic() - self._last_update < self.loop_alive_s

    def _wait_applied(self, req: _SwitchRequest, timeout: float) -> bool:
        deadline = _time.monotonic() + timeout if timeout > 0 else float("inf")
        self._pending = req
        while True:
            if req.done.wait(0.02):
                return True
            if self.direct_switch and not self._loop_alive():
                with self._rt_lock:
                    if self._pending is req:
                        self._apply(req, self._now)
                return True
            if _time.monotonic() > deadline:
                with self._rt_lock:
                    if self._pending is req:
                        self._pending = None
                        return self._fail(f"switch not applied within timeout {timeout} s")
                return True

    def _apply(self, req: _SwitchRequest, time: float) -> None:
        """Real-time part: stop, hardware do_switch, start; then record claims."""
        for c in req.stop:
            c.stop_request(time)
        try:
            self.hw.do_switch(req.start_names, req.stop_names)
        except Exception:  # noqa: BLE001 - nothing leaves the loop
            log.exception("do_switch raised")
        for c in req.start:
            c.start_request(time)
        self.refresh_claims()
        self.claims_version += 1
        self.switch_count += 1
        self._pending = None
        req.done.set()

    def refresh_claims(self) -> None:
        """Mirror the running controllers' claims into ``hw.interfaces[*].claims``."""
        for hi in self.hw.interfaces.values():
            hi.claims.clear()
        for c in self._rt_list:
            if c.state != RUNNING:
                continue
            for iface, joints in c.claimed:
                hi = self.hw.interfaces.get(iface)
                if hi is not None and iface not in NON_CLAIMING_INTERFACES:
                    for j in joints:
                        hi.claims[j] = c.name

    # -- real-time ------------------------------------------------------------
    def update(self, time: float, period: float) -> None:
        """Update running controllers, then apply a pending switch (real-time safe)."""
        with self._rt_lock:
            self._now = time
            for c in self._rt_list:
                if c.state == RUNNING:
                    c.update_request(time, period)
                    if c.state != RUNNING:       # aborted in its update
                        self._claims_dirty = True
            if self._pending is not None:
                self._apply(self._pending, time)
            self.update_count += 1
            self._last_update = _time.monotonic()

    def running_claims_changed(self) -> bool:
        """True if a running controller aborted since the claims were mirrored (then ``refresh_claims``)."""
        if self._claims_dirty:
            self._claims_dirty = False
            self.claims_version += 1
            return True
        return False

    def abort_running(self, time: float, reason: str) -> list[str]:
        """Abort every running controller with ``reason`` (loop thread; e.g. the hardware was lost).

        Returns the names aborted; the claims are mirrored again at once.
        """
        with self._rt_lock:
            names = []
            for c in self._rt_list:
                if c.state == RUNNING:
                    c.abort_request(time, reason)
                    names.append(c.name)
            if names:
                self.refresh_claims()
                self.claims_version += 1
            return names

    def notify_hardware(self, time: float, text: str, skip: Sequence[str] = ()) -> None:
        """Pass a hardware event to every controller that takes one (``on_hardware_event``), but those named
        in ``skip``."""
        for c in self._rt_list:
            if c.name in skip:
                continue
            cb = getattr(c, "on_hardware_event", None)
            if cb is not None:
                try:
                    cb(time, text)
                except Exception:  # noqa: BLE001 - nothing leaves the loop
                    pass

    def stop_all(self, time: float) -> None:
        """Stop every running controller now (shutdown path; not for the loop)."""
        with self._rt_lock:
            for c in self._rt_list:
                c.stop_request(time)
            self.refresh_claims()
            self.claims_version += 1

