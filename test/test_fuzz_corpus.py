"""Fuzz regressions: every input bench/fuzz.py kept (test/fuzz_corpus/<harness>/) and every seed goes through its
harness again; a parser may accept or refuse it with its own error, never raise anything else. Property-based
cases (hypothesis) on top, and the Modbus corpus over real Modbus TCP against the Robotiq simulator, which must
keep serving a real client after each frame.
"""
from __future__ import annotations

import socket

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzz_targets import HARNESSES, corpus_files

CASES = [(n, p) for n in HARNESSES for p in corpus_files(n)]


def test_every_harness_has_a_kept_corpus():
    missing = [n for n in HARNESSES if not corpus_files(n)]
    assert not missing, f"no kept fuzz corpus for {missing}: run bench/fuzz.py"


@pytest.mark.parametrize("name", list(HARNESSES))
def test_seeds_parse(name):
    for s in HARNESSES[name].seeds():
        HARNESSES[name].target(s)


@pytest.mark.parametrize("name,path", CASES, ids=[f"{n}/{p.name[:12]}" for n, p in CASES])
def test_corpus_input_replays(name, path):
    HARNESSES[name].target(path.read_bytes())


_FAST = ["rsi_xml", "rdt_packets", "modbus_frames", "activate_cmd", "inputs_messages"]


@pytest.mark.parametrize("name", _FAST)
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=512))
def test_random_bytes(name, data):
    HARNESSES[name].target(data)


@settings(max_examples=200, deadline=None)
@given(cmd=st.text(alphabet=st.sampled_from(list("+-*,; \t.globalhomex_1éΩ\x00")), max_size=80))
def test_activate_cmd_text(cmd):
    HARNESSES["activate_cmd"].target(cmd.encode("utf-8"))


def _tcp_frames(name: str) -> list[bytes]:
    return [p.read_bytes() for p in corpus_files(name)] + HARNESSES[name].seeds()


def test_modbus_corpus_over_real_tcp():
    """Each kept frame goes to the Robotiq simulator over a real TCP connection; a real client still reads."""
    from etasl_ros_control.devices.robotiq import COMM_FAULT, RobotiqClient
    from etasl_ros_control.devices.robotiq_sim import RobotiqSimulator
    with RobotiqSimulator() as sim:
        port = sim.start_tcp(0)
        for frame in _tcp_frames("modbus_frames"):
            with socket.create_connection(("127.0.0.1", port), timeout=2.0) as s:
                s.sendall(frame)
                s.settimeout(0.2)
                try:
                    s.recv(512)
                except (socket.timeout, ConnectionError):
                    pass
        client = RobotiqClient("tcp", "127.0.0.1", port)
        try:
            assert client.connect(), "the simulator stopped serving after the fuzz frames"
            st_ = client.poll()
            # the frames may hold valid writes (the gripper then reports its own faults): it must still answer
            assert client.connected and st_.gFLT != COMM_FAULT, st_
        finally:
            client.close()


# ------------------------------------------------------------------ what the fuzzer found, as named cases
def test_step_file_that_crashes_open_cascade_is_an_import_error(tmp_path):
    """An entity of an unknown type (CARTESIAN_POINT misspelt) that another entity refers to kills Open
    CASCADE with SIGSEGV; the reader runs it in a child first and names it."""
    from fuzz_targets import REPO
    from etasl_ros_control.cad.readers.step_reader import read_step
    from etasl_ros_control.exceptions import CadImportError
    text = (REPO / "config" / "cad" / "hinge.step").read_text()
    good = "#236 = CARTESIAN_POINT('',(9.223420039979,0.))"
    assert text.count(good) == 1
    bad = tmp_path / "hinge_unknown_entity.step"
    bad.write_text(text.replace(good, "#236 = SARTESIAN_POINT('',(9.223420039979,0.))"))
    with pytest.raises(CadImportError, match=r"Open CASCADE crashed reading it \(signal 11\)"):
        read_step(bad)
    assert read_step(REPO / "config" / "cad" / "hinge.step").components   # the good file still reads


@pytest.mark.parametrize("suffix", [".py", ".lua"])
def test_task_file_that_is_not_utf8(tmp_path, suffix):
    from etasl_ros_control.exceptions import TaskDefinitionError
    from etasl_ros_control.task import TaskContext
    from etasl_ros_control.taskfile import load_task_file
    p = tmp_path / f"task{suffix}"
    p.write_bytes(b"-- task\n" + bytes([0xdc, 0x80, 0xff]) + b"\n")
    with pytest.raises(TaskDefinitionError, match=r"task\.(py|lua): not UTF-8 text \(byte 10\)"):
        load_task_file(TaskContext([]), str(p))


def test_joint_limits_file_that_is_not_utf8(tmp_path):
    from etasl_ros_control.exceptions import JointLimitsError
    from etasl_ros_control.limits import load_joint_limits
    p = tmp_path / "limits.yaml"
    p.write_bytes(b"joint_limits:\n  joint_a1: {max_velocity: \xcf\x01}\n")
    with pytest.raises(JointLimitsError, match="cannot read joint limits"):
        load_joint_limits(["joint_a1"], str(p))


@pytest.mark.parametrize("key,value", [("tool_speed_limit", "0.5x"), ("init_horizon", -1.0), ("init_tol", float("nan"))])
def test_controller_number_parameters_are_checked(key, value):
    import fuzz_targets
    from etasl_ros_control.control.controller_base import ControllerEnv
    from etasl_ros_control.control.etasl_controller import EtaslController
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.hardware.integrator import IntegratorHW
    joints, urdf = fuzz_targets._kr6()
    ctrl = EtaslController()
    ctrl.name = "etasl_controller_cmd"
    params = {"task_specification": "config/tasks/peg_in_hole.py", key: value}
    with pytest.raises(EtaslError, match=rf"etasl_controller_cmd/{key} must be a number >= 0"):
        ctrl.init(IntegratorHW(joints), params, ControllerEnv(limits=fuzz_targets._kr6_limits(), robot_description=urdf))


@pytest.mark.parametrize("doc", ["joint_limits", "- 1\n- 2\n", "42\n"])
def test_joint_limits_document_that_is_not_a_mapping(tmp_path, doc):
    from etasl_ros_control.exceptions import JointLimitsError
    from etasl_ros_control.limits import load_joint_limits
    p = tmp_path / "limits.yaml"
    p.write_text(doc)
    with pytest.raises(JointLimitsError, match="expected a mapping joint -> limits"):
        load_joint_limits(["joint_a1"], str(p))


@pytest.mark.parametrize("key,value,match", [
    ("input", {"names": [{"a": 1}], "types": ["Scalar"]}, "input/names must be distinct non-empty strings"),
    ("input", {"names": ["speed", "speed"], "types": ["Scalar", "Scalar"]}, "input/names must be distinct"),
    ("input_frames", {"tgt": 3}, "input_frames must map input names to frame ids")])
def test_controller_io_parameters_are_checked(key, value, match):
    import fuzz_targets
    from etasl_ros_control.control.controller_base import ControllerEnv
    from etasl_ros_control.control.etasl_controller import EtaslController
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.hardware.integrator import IntegratorHW
    joints, urdf = fuzz_targets._kr6()
    ctrl = EtaslController()
    ctrl.name = "etasl_controller_cmd"
    with pytest.raises(EtaslError, match=match):
        ctrl.init(IntegratorHW(joints), {"task_specification": "x.py", key: value},
                  ControllerEnv(limits=fuzz_targets._kr6_limits(), robot_description=urdf))


def test_step_read_child_times_out_and_the_server_keeps_serving():
    """A read that overruns its timeout ends as a CadImportError (the child dies of its own timer); the server
    answers the next request; a killed server is restarted on the next request; close() stops it."""
    from fuzz_targets import REPO
    from etasl_ros_control.cad.readers.occ_child import OccChild
    from etasl_ros_control.exceptions import CadImportError
    hinge = str(REPO / "config" / "cad" / "hinge.step")
    reader = OccChild()
    try:
        n = len(reader.read(hinge).components)
        assert n == 2
        with pytest.raises(CadImportError, match=r"did not finish reading it within 0.001 s"):
            reader.read(hinge, timeout_s=0.001)
        assert len(reader.read(hinge).components) == n
        reader._proc.kill()
        reader._proc.wait()
        assert len(reader.read(hinge).components) == n
    finally:
        proc = reader._proc
        reader.close()
    assert proc.poll() is not None
