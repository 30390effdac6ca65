"""ControllerManager semantics (ROS-free): load/unload/list, every strictness case,
resource conflicts, both-lists, refused prepare_switch, switches applied in the loop."""
from __future__ import annotations

import threading

import pytest

from etasl_ros_control.control.controller_base import ControllerBase
from etasl_ros_control.control.controller_manager import (BEST_EFFORT, STRICT, ControllerManager,
                                                          ControllerRegistry, default_registry)
from etasl_ros_control.control.hardware_interface import (JOINT_STATE_INTERFACE, VELOCITY_JOINT_INTERFACE,
                                                          RobotHW)

JOINTS = ["j1", "j2", "j3"]


class Recorder(ControllerBase):
    """Claims ``joints`` on the velocity interface and records lifecycle calls."""

    def init(self, hw, params, env):
        self.calls = []
        self.threads = {}
        self.claimed = [(params.get("interface", VELOCITY_JOINT_INTERFACE), list(params.get("joints", [])))]
        self.raise_in_update = params.get("raise_in_update", False)
        return not params.get("refuse_init", False)

    def starting(self, time):
        self.calls.append("starting")
        self.threads["starting"] = threading.get_ident()

    def update(self, time, period):
        self.calls.append("update")
        if self.raise_in_update:
            raise RuntimeError("boom")

    def stopping(self, time):
        self.calls.append("stopping")


class RefusingHW(RobotHW):
    refuse = False

    def prepare_switch(self, start, stop):
        return not self.refuse


PARAMS = {
    "a": {"type": "test/Recorder", "joints": ["j1", "j2"]},
    "b": {"type": "test/Recorder", "joints": ["j3"]},
    "c": {"type": "test/Recorder", "joints": ["j2", "j3"]},     # conflicts with a and b
    "d": {"type": "test/Alias", "joints": []},
    "bad_type": {"type": "nope/Nope"},
    "no_type": {"joints": ["j1"]},
    "refuses": {"type": "test/Recorder", "refuse_init": True},
    "bad_joint": {"type": "test/Recorder", "joints": ["j9"]},
    "raiser": {"type": "test/Recorder", "joints": ["j1"], "raise_in_update": True},
}


@pytest.fixture
def cm():
    reg = ControllerRegistry()
    reg.register("test/Recorder", Recorder, aliases=("test/Alias",))
    hw = RefusingHW(JOINTS)
    m = ControllerManager(hw, PARAMS.get, registry=reg)
    for n in "abcd":
        assert m.load_controller(n)
    return m


def states(cm):
    return {i.name: i.state for i in cm.list_controllers()}


def test_load_errors_are_clear(cm):
    assert not cm.load_controller("a") and "already loaded" in cm.last_error
    assert not cm.load_controller("bad_type") and "unknown controller type 'nope/Nope'" in cm.last_error
    assert not cm.load_controller("no_type") and "no_type/type" in cm.last_error
    assert not cm.load_controller("missing") and "no parameters" in cm.last_error
    assert not cm.load_controller("refuses") and "initializing" in cm.last_error
    assert not cm.load_controller("bad_joint") and "j9" in cm.last_error
    assert set(states(cm)) == set("abcd")


def test_list_reports_type_state_and_claims(cm):
    infos = {i.name: i for i in cm.list_controllers()}
    assert infos["a"].state == "initialized" and infos["a"].type == "test/Recorder"
    assert infos["a"].claimed_resources == [(VELOCITY_JOINT_INTERFACE, ["j1", "j2"])]
    assert infos["d"].type == "test/Alias"
    types, bases = cm.list_controller_types()
    assert "test/Recorder" in types and "test/Alias" in types and len(types) == len(bases)


def test_default_registry_accepts_original_alias():
    reg = default_registry()
    assert reg.resolve("etasl_ros_controllers/EtaslController").name == "etasl_ros_control/EtaslController"
    assert reg.resolve("joint_state_controller/JointStateController")


def test_start_stop_lifecycle_and_claims(cm):
    assert cm.switch_controller(["a", "b"], [], STRICT)
    assert states(cm)["a"] == "running" and states(cm)["b"] == "running"
    assert cm.hw.interfaces[VELOCITY_JOINT_INTERFACE].claims == {"j1": "a", "j2": "a", "j3": "b"}
    cm.update(0.004, 0.004)
    assert cm.get("a").calls == ["starting", "update"]
    assert cm.get("c").calls == []
    assert cm.switch_controller([], ["a"], STRICT)
    assert states(cm)["a"] == "stopped"
    assert cm.get("a").calls[-1] == "stopping"
    assert cm.hw.interfaces[VELOCITY_JOINT_INTERFACE].claims == {"j3": "b"}
    assert cm.switch_controller(["a"], [], STRICT)       # stopped controllers restart
    assert states(cm)["a"] == "running"


@pytest.mark.parametrize("strictness, ok", [(STRICT, False), (BEST_EFFORT, True), (0, True)])
def test_unknown_controller(cm, strictness, ok):
    assert cm.switch_controller(["a", "ghost"], [], strictness) is ok
    assert (states(cm)["a"] == "running") is ok
    assert cm.switch_controller([], ["ghost"], strictness) is ok


@pytest.mark.parametrize("strictness, ok", [(STRICT, False), (BEST_EFFORT, True)])
def test_stop_not_running(cm, strictness, ok):
    assert cm.switch_controller(["b"], ["a"], strictness) is ok
    assert (states(cm)["b"] == "running") is ok


@pytest.mark.parametrize("strictness, ok", [(STRICT, False), (BEST_EFFORT, True)])
def test_start_already_running(cm, strictness, ok):
    assert cm.switch_controller(["a"], [], STRICT)
    assert cm.switch_controller(["a", "b"], [], strictness) is ok
    assert (states(cm)["b"] == "running") is ok
    assert len([c for c in cm.get("a").calls if c == "starting"]) == 1


@pytest.mark.parametrize("strictness", [STRICT, BEST_EFFORT])
def test_running_in_both_lists_fails(cm, strictness):
    assert cm.switch_controller(["a"], [], STRICT)
    assert not cm.switch_controller(["a"], ["a"], strictness)
    assert states(cm)["a"] == "running"
    assert cm.get("a").calls.count("stopping") == 0


@pytest.mark.parametrize("strictness", [STRICT, BEST_EFFORT])
def test_resource_conflict_fails_whatever_strictness(cm, strictness):
    assert not cm.switch_controller(["a", "c"], [], strictness)
    assert "resource" in cm.last_error
    assert states(cm)["a"] == "initialized"
    assert cm.switch_controller(["a"], [], STRICT)
    assert not cm.switch_controller(["c"], [], strictness)       # j2 held by running a
    assert cm.switch_controller(["c"], ["a"], strictness)        # stopping a frees j2
    assert states(cm) == {"a": "stopped", "b": "initialized", "c": "running", "d": "initialized"}


def test_joint_state_interface_claims_nothing():
    reg = ControllerRegistry()
    reg.register("test/Recorder", Recorder)
    params = {n: {"type": "test/Recorder", "interface": JOINT_STATE_INTERFACE, "joints": JOINTS}
              for n in ("s1", "s2")}
    m = ControllerManager(RobotHW(JOINTS), params.get, registry=reg)
    assert m.load_controller("s1") and m.load_controller("s2")
    assert m.switch_controller(["s1", "s2"], [], STRICT)


@pytest.mark.parametrize("strictness", [STRICT, BEST_EFFORT])
def test_refused_prepare_switch_fails(cm, strictness):
    cm.hw.refuse = True
    assert not cm.switch_controller(["a"], [], strictness)
    assert "prepare_switch" in cm.last_error and states(cm)["a"] == "initialized"


def test_unload_running_fails(cm):
    assert cm.switch_controller(["a"], [], STRICT)
    assert not cm.unload_controller("a")
    assert not cm.unload_controller("ghost")
    assert cm.unload_controller("b") and "b" not in states(cm)


def test_reload_libraries(cm):
    assert not cm.reload_controller_libraries(False)
    assert cm.switch_controller(["a"], [], STRICT)
    assert cm.reload_controller_libraries(True)
    assert states(cm) == {}


def test_exception_in_update_aborts_and_loop_continues(cm):
    cm.param_source = PARAMS.get
    assert cm.switch_controller(["b"], [], STRICT)
    assert cm.load_controller("raiser") and cm.switch_controller(["raiser"], [], STRICT)
    cm.update(0.0, 0.004)
    assert states(cm)["raiser"] == "aborted" and "boom" in cm.get("raiser").abort_reason
    assert states(cm)["b"] == "running"
    assert cm.running_claims_changed()


def test_switch_is_applied_inside_the_running_loop(cm):
    stop = threading.Event()
    updates = []

    def loop():
        while not stop.is_set():
            cm.update(0.0, 0.004)
            updates.append(1)

    th = threading.Thread(target=loop)
    th.start()
    try:
        while not updates:
            pass
        assert cm.switch_controller(["a"], [], STRICT, start_asap=True, timeout=5.0)
        assert cm.get("a").threads["starting"] == th.ident
        assert cm.switch_controller(["b"], ["a"], STRICT)
        assert states(cm)["b"] == "running" and states(cm)["a"] == "stopped"
    finally:
        stop.set()
        th.join()


def test_switch_waits_for_the_loop_when_direct_switch_is_off(cm):
    cm.direct_switch = False                  # the control node's setting
    assert not cm.switch_controller(["a"], [], STRICT, timeout=0.1)
    assert "timeout" in cm.last_error and states(cm)["a"] == "initialized"
    cm.update(0.0, 0.004)                     # a cancelled request is not applied later
    assert states(cm)["a"] == "initialized"
