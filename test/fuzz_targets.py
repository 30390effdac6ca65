"""Fuzz targets: one per parser of outside input (bench/fuzz.py runs them, test_fuzz_corpus.py replays them).

Each target takes raw bytes, feeds them to the real parser and returns normally when the parser either accepts
the input or refuses it with its own error type (every parser here raises an ``EtaslError`` subclass, or the
library's own error where a library parses: yaml.YAMLError, pymodbus' ModbusException). Anything else that
escapes is a crash. ``seeds()`` gives well-formed inputs to start from (shipped files and formatted messages).

The targets touch nothing outside a private temporary folder (file parsers read a file written there) and open
no socket: the Modbus harness decodes frames in process; test_fuzz_corpus.py also replays its corpus over real
Modbus TCP.
"""
from __future__ import annotations

import functools
import math
import os
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / "test" / "fuzz_corpus"


@dataclass(frozen=True)
class Harness:
    """A fuzz target: ``target(data)`` returns or raises a crash; ``seeds()`` well-formed inputs."""

    name: str
    target: Callable[[bytes], None]
    seeds: Callable[[], list[bytes]]
    doc: str


@functools.lru_cache(maxsize=1)
def _tmp() -> Path:
    return Path(tempfile.mkdtemp(prefix="etasl-fuzz-"))


def _as_text(data: bytes) -> str:
    return data.decode("utf-8", errors="replace")


# ------------------------------------------------------------------ RSI (both modes, both directions)
def _rsi_seeds() -> list[bytes]:
    from etasl_ros_control.hardware.kuka_rsi.rsi_xml import format_reply, format_state
    pos = (0.0, -90.0, 90.0, 0.0, 90.0, 0.0)
    return [format_state("velocity", 123456, pos, pos), format_state("position", 7, pos, pos, delay=2),
            format_reply("velocity", (0.01,) * 6, 123456), format_reply("position", pos, 7)]


def rsi_target(data: bytes) -> None:
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.hardware.kuka_rsi.rsi_xml import RsiState, parse_ipoc, parse_reply
    parse_ipoc(data)
    for mode in ("velocity", "position"):
        st = RsiState(mode)
        try:
            st.parse(data)
            assert all(map(math.isfinite, st.position)), "a parsed state holds a non-finite position"
        except EtaslError:
            pass
        try:
            ipoc, vals = parse_reply(mode, data)
            assert isinstance(ipoc, int) and len(vals) == 6
        except EtaslError:
            pass


# ------------------------------------------------------------------ ATI NetF/T RDT
def _rdt_seeds() -> list[bytes]:
    from etasl_ros_control.devices.netft import RdtRecord, pack_request, pack_response
    return [pack_request(2, 0), pack_request(0x42, 10),
            pack_response(RdtRecord(1, 2, 0, (1.0, -2.0, 3.0), (0.1, 0.2, -0.3)))]


def rdt_target(data: bytes) -> None:
    from etasl_ros_control.devices.netft import decode_status, parse_response, status_is_error, unpack_request
    from etasl_ros_control.exceptions import EtaslError
    try:
        unpack_request(data)
    except EtaslError:
        pass
    try:
        rec = parse_response(data)
        decode_status(rec.status)
        status_is_error(rec.status)
        assert all(map(math.isfinite, rec.force + rec.torque))
    except EtaslError:
        pass


# ------------------------------------------------------------------ Modbus (Robotiq 2F over TCP and RTU framing)
def _modbus_seeds() -> list[bytes]:
    from etasl_ros_control.devices.robotiq import GripperCommand, pack_command
    regs = pack_command(GripperCommand(rACT=1, rGTO=1, rPR=255, rSP=255, rFR=150))
    body = struct.pack(">BHHB", 16, 0x03E8, len(regs), 2 * len(regs)) + struct.pack(f">{len(regs)}H", *regs)
    write = struct.pack(">HHHB", 1, 0, len(body) + 1, 9) + body
    read = struct.pack(">HHHBBHH", 2, 0, 6, 9, 4, 0x07D0, 3)
    reply = struct.pack(">HHHBBB", 2, 0, 9, 9, 4, 6) + bytes([0xF9, 0, 0, 0xFF, 0xFF, 0])
    return [write, read, reply]


@functools.lru_cache(maxsize=1)
def _modbus_framers():
    from pymodbus.framer import FramerRTU, FramerSocket
    from pymodbus.pdu import DecodePDU
    return [(F, DecodePDU(srv)) for F in (FramerSocket, FramerRTU) for srv in (True, False)]


def modbus_target(data: bytes) -> None:
    """Decode ``data`` as TCP and RTU frames, server and client side; registers go to the gripper's codecs."""
    from pymodbus.exceptions import ModbusException
    from etasl_ros_control.devices.robotiq import unpack_command, unpack_status
    from etasl_ros_control.devices.robotiq_sim import GripperModel
    from etasl_ros_control.exceptions import EtaslError
    for framer_cls, decoder in _modbus_framers():
        framer = framer_cls(decoder)
        try:
            used, pdu = framer.handleFrame(data, 0, 0)
        except ModbusException:
            continue
        assert 0 <= used <= len(data)
        regs = list(getattr(pdu, "registers", None) or [])
        if not regs:
            continue
        try:
            st = unpack_status(regs)
            assert 0 <= st.gPO <= 255
            cmd = unpack_command(regs)
            GripperModel().apply(cmd)
        except EtaslError:
            pass


# ------------------------------------------------------------------ activate_cmd
_GROUPS = ["global.home", "global.pickup_lineup_1", "global.pickup_closein_1", "global.insert_1", "global.x"]


def _cmd_seeds() -> list[bytes]:
    return [b"+global.home", b"-global.pickup_lineup_1 +global.pickup_closein_1", b"-global.* +x;+insert_1,-home"]


def activate_cmd_target(data: bytes) -> None:
    from etasl_ros_control.solver import MAX_CMD_LENGTH, MAX_CMD_TOKENS, parse_activate_cmd
    ops, err = parse_activate_cmd(_as_text(data), _GROUPS, MAX_CMD_LENGTH, MAX_CMD_TOKENS)
    assert isinstance(err, str)
    if err:
        assert ops == [], "a refused command returned operations"
    for sign, groups in ops:
        assert sign in "+-" and set(groups) <= set(_GROUPS)


# ------------------------------------------------------------------ mate files (thesis exporter calc/read, neutral YAML)
_MATE_FILES = ["pegbar_calc.txt", "pegbar_read.txt", "pegbar.mates.yaml", "box_corner.mates.yaml",
               "plate_two_pins.mates.yaml", "shaft_key_hub.mates.yaml"]


def _mate_seeds() -> list[bytes]:
    # the format travels in the first byte, so one harness covers all three readers
    out = []
    for i, name in enumerate(_MATE_FILES):
        out.append(bytes([i]) + (REPO / "config" / "cad" / name).read_bytes())
    return out


def mates_target(data: bytes) -> None:
    from etasl_ros_control.cad.readers.mate_readers import read_mates
    from etasl_ros_control.exceptions import EtaslError
    if not data:
        return
    name = _MATE_FILES[data[0] % len(_MATE_FILES)]
    path = _tmp() / name
    path.write_bytes(data[1:])
    side = REPO / "config" / "cad" / "pegbar_side.yaml" if name.endswith(".txt") else None
    try:
        read_mates(path, side)
    except EtaslError:
        pass


# ------------------------------------------------------------------ STEP assemblies
def _step_seeds() -> list[bytes]:
    return [(REPO / "config" / "cad" / n).read_bytes() for n in ("ball_socket.step", "hinge.step")]


def step_target(data: bytes) -> None:
    from etasl_ros_control.cad.readers.step_import import read_step_mates
    from etasl_ros_control.exceptions import EtaslError
    path = _tmp() / "fuzz.step"
    path.write_bytes(data)
    try:
        read_step_mates(path)
    except EtaslError:
        pass


# ------------------------------------------------------------------ Lua task files
@functools.lru_cache(maxsize=1)
def _kr6():
    from etasl_ros_control import kr6
    return list(kr6.KR6_JOINTS), Path(kr6.KR6_URDF_FILE).read_text()


def _lua_seeds() -> list[bytes]:
    return [p.read_bytes() for p in sorted((REPO / "config" / "tasks").glob("*.lua"))]


def lua_target(data: bytes) -> None:
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.task import TaskContext
    from etasl_ros_control.taskfile import load_task_file
    joints, urdf = _kr6()
    path = _tmp() / "fuzz_task.lua"
    path.write_bytes(data)
    try:
        load_task_file(TaskContext(joints, robot_description=urdf), str(path), warn=lambda _m: None)
    except EtaslError:
        pass


# ------------------------------------------------------------------ controller / joint-limits YAML
def _yaml_seeds() -> list[bytes]:
    return [(REPO / "config" / n).read_bytes() for n in ("etasl_demo.yaml", "smach_peg.yaml", "joint_limits.yaml",
                                                       "ur5e_joint_limits.yaml")]


class _NoTask(Exception):
    """Raised in place of building the task: the YAML was accepted up to the task load."""


def yaml_target(data: bytes) -> None:
    """A YAML document as roslaunch would load it: each controller's parameters through the eTaSL controller's
    parameter checks (up to its task load), joint limits through the limits reader."""
    import yaml
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.limits import load_joint_limits
    joints, _ = _kr6()
    try:
        doc = yaml.safe_load(_as_text(data))
    except (yaml.YAMLError, RecursionError):
        return
    path = _tmp() / "limits.yaml"
    path.write_bytes(data)
    try:
        load_joint_limits(joints, str(path))
    except EtaslError:
        pass
    if isinstance(doc, dict):
        for name, params in list(doc.items())[:8]:
            if isinstance(params, dict):
                _controller_params(str(name), params)


@functools.lru_cache(maxsize=1)
def _kr6_limits():
    from etasl_ros_control.limits import JointLimitsArrays, load_joint_limits
    joints, _ = _kr6()
    return JointLimitsArrays.from_limits(load_joint_limits(joints, str(REPO / "config" / "joint_limits.yaml")))


def _controller_params(name: str, params: dict) -> None:
    from etasl_ros_control.control.controller_base import ControllerEnv
    from etasl_ros_control.control.etasl_controller import EtaslController
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.hardware.integrator import IntegratorHW
    joints, urdf = _kr6()
    ctrl = EtaslController()
    ctrl.name = name

    def no_task(*_a, **_k):
        raise _NoTask()
    ctrl._build_solver = no_task          # the parameter checks are under test, not the task compile
    try:
        ctrl.init(IntegratorHW(joints), params, ControllerEnv(limits=_kr6_limits(), robot_description=urdf))
    except (EtaslError, _NoTask):
        pass


# ------------------------------------------------------------------ input channel messages
_INPUT_TYPES = ["Scalar", "Vector", "Rotation", "Frame", "Twist", "Wrench", "WrenchStamped", "PoseStamped"]


def _inputs_seeds() -> list[bytes]:
    out = []
    for i in range(len(_INPUT_TYPES)):
        vals = [0.0, 0.0, 0.0, 1.0, 0.5, -0.25, 0.0, 0.0, 1.0, 2.0]
        out.append(bytes([i]) + struct.pack("<10d", *vals))
    return out


class _Obj:
    def __init__(self, **kw):
        self.__dict__.update(kw)


def _fake_msg(type_name: str, v: list[float], frame: str):
    vec = lambda a, b, c: _Obj(x=a, y=b, z=c)   # noqa: E731
    quat = _Obj(x=v[0], y=v[1], z=v[2], w=v[3])
    pose = _Obj(position=vec(v[4], v[5], v[6]), orientation=quat)
    wrench = _Obj(force=vec(*v[0:3]), torque=vec(*v[3:6]))
    header = _Obj(frame_id=frame, stamp=_Obj(secs=0, nsecs=0))
    return {"Scalar": _Obj(data=v[0]), "Vector": vec(*v[0:3]), "Rotation": quat, "Frame": pose,
            "Twist": _Obj(linear=vec(*v[0:3]), angular=vec(*v[3:6])), "Wrench": wrench,
            "WrenchStamped": _Obj(header=header, wrench=wrench),
            "PoseStamped": _Obj(header=header, pose=pose)}[type_name]


def inputs_target(data: bytes) -> None:
    """A message of each input type with fuzzed fields -> engine value -> the input's checks (ranges, rotation)."""
    import numpy as np
    from etasl_ros_control.control.ros_messages import msg_to_value
    from etasl_ros_control.exceptions import EtaslError
    from etasl_ros_control.task.values import default_range, default_value, write_value
    if not data:
        return
    t = _INPUT_TYPES[data[0] % len(_INPUT_TYPES)]
    raw = data[1:81].ljust(80, b"\0")
    v = list(struct.unpack("<10d", raw))
    frame = _as_text(data[81:]) or "ft_frame"
    base = {"WrenchStamped": "Wrench", "PoseStamped": "Frame"}.get(t, t)
    view = default_value(base)
    before = view.copy()
    try:
        value = msg_to_value(t, _fake_msg(t, v, frame), frame="ft_frame" if t.endswith("Stamped") else None)
        write_value(base, value, "fuzz", view, default_range(base))
        assert np.all(np.isfinite(view)), "an accepted input holds a non-finite value"
    except EtaslError:
        assert np.array_equal(view, before), "a refused input changed the value"


HARNESSES: dict[str, Harness] = {h.name: h for h in [
    Harness("rsi_xml", rsi_target, _rsi_seeds, "KUKA RSI state datagrams and replies, velocity and position mode"),
    Harness("rdt_packets", rdt_target, _rdt_seeds, "ATI NetF/T RDT requests and responses"),
    Harness("modbus_frames", modbus_target, _modbus_seeds, "Modbus TCP/RTU frames to and from the Robotiq 2F"),
    Harness("activate_cmd", activate_cmd_target, _cmd_seeds, "activate_cmd strings"),
    Harness("mates_files", mates_target, _mate_seeds, "mate files: thesis calc/read exports, neutral YAML"),
    Harness("step_files", step_target, _step_seeds, "STEP assemblies (Open CASCADE reader + mate inference)"),
    Harness("lua_tasks", lua_target, _lua_seeds, "eTaSL Lua task files"),
    Harness("yaml_config", yaml_target, _yaml_seeds, "controller and joint-limits YAML"),
    Harness("inputs_messages", inputs_target, _inputs_seeds, "controller input channel messages"),
]}


def corpus_files(name: str) -> list[Path]:
    """The kept corpus of harness ``name`` (test/fuzz_corpus/<name>/*)."""
    d = CORPUS / name
    return sorted(p for p in d.iterdir() if p.is_file()) if d.is_dir() else []


def env_for_children() -> dict[str, str]:
    """Environment of a fuzz child: the package importable the same way as here."""
    env = dict(os.environ)
    return env
