"""The scene simulator node's plant (ROS-free): joint input, gripper, scans, faults, one step.

:class:`ScenePlant` is everything the ``scene_simulator`` node does besides
converting messages: it takes the robot's joint positions and the gripper's
status, applies the stack's fault rule to the joint input (a NaN/short
sample keeps the last good one and is counted; ``max_consecutive_faults``
of them in a row, or no good sample for ``max_input_age_s`` of monotonic
wall time, put the plant in ``error: <reason>`` until :meth:`restart`),
runs the scene physics (:class:`scene_sim.SceneSim`) with the tool poses
from forward kinematics, and returns what the node publishes as plain
numpy arrays and strings (:class:`PlantOutput`). Thread safe: ROS callbacks
and the timer may call it from different threads.

Units: m, rad, s (monotonic wall time), N, N*m; poses T_base_<frame> in the
layout's base frame.
"""
from __future__ import annotations

import dataclasses
import json
import math
import threading
from typing import Optional, Sequence

import numpy as np

from ..exceptions import InputError
from .peg_geometry import PegLayout
from .scene_sim import (ARM_JOINTS, CameraFault, SceneSim, ToolKinematics, gripper_closed, make_scene,
                        parse_camera_faults)

__all__ = ["ScenePlant", "PlantOutput", "parse_peg_numbers", "exact_grasp", "FINGER_STROKE_M"]

FINGER_STROKE_M = 0.0425      # [m] Robotiq 2F-85 finger_joint travel at gPO = 255
STATE_REPUBLISH_S = 1.0       # [s] the state JSON is published on change and at least this often


@dataclasses.dataclass
class PlantOutput:
    """What one :meth:`ScenePlant.step` gives the node to publish.

    Attributes:
        wrench_ft: (Fx, Fy, Fz [N], Tx, Ty, Tz [N*m]) on the tool in ``ft_frame``;
            None while the plant waits for joints or is in error (nothing published).
        T_base_pegs: (peg name, true pose T_base_peg 4x4) of every peg, for TF.
        state_json: the state JSON to publish, or None when unchanged and
            published less than ``STATE_REPUBLISH_S`` ago.
        status: ``ok``, ``waiting for /joint_states`` or ``error: <reason>``.
        finger_position_m: both finger joints' position [m] from the gripper's
            gPO, None before the first gripper status.
    """

    wrench_ft: Optional[np.ndarray]
    T_base_pegs: list[tuple[str, np.ndarray]]
    state_json: Optional[str]
    status: str
    finger_position_m: Optional[float]


def parse_peg_numbers(value) -> list[int]:
    """Peg numbers from a parameter: a list, one int, or a string like ``'[2, 3]'`` / ``'2,3'``.

    Raises:
        InputError: a value that is not a peg number.
    """
    if value is None or value == "":
        return []
    if isinstance(value, (int, float)):
        value = [value]
    if isinstance(value, str):
        value = [v for v in value.strip().strip("[]").replace(",", " ").split() if v]
    try:
        return [int(v) for v in value]
    except (TypeError, ValueError):
        raise InputError(f"~missing_pegs must be a list of peg numbers 1..5, got {value!r}") from None


def exact_grasp(layout: PegLayout) -> PegLayout:
    """The layout with the gripper's centring residual off (the V-groove centres exactly)."""
    return dataclasses.replace(layout, grasp=dataclasses.replace(layout.grasp, precision=0.0, tilt_precision=0.0))


class ScenePlant:
    """Joint input + gripper + camera + scene physics of the simulated peg cell.

    Args:
        layout: the cell layout (:func:`peg_geometry.load_layout`).
        kin: forward kinematics of the robot (``peg_tip`` and ``ft_frame``).
        seed: scene seed (diameters, camera noise, grasp residual).
        noise: camera noise on.
        missing: pegs (1-based) not in the rack.
        camera_fault: camera fault spec (:func:`scene_sim.parse_camera_faults`).
        max_input_age_s: joint input older than this [s] (monotonic) -> error.
        max_consecutive_faults: bad joint samples in a row -> error.
        physics: the world that judges contact: ``rules`` (stepped in :meth:`step`) or
            ``mujoco`` (stepped against wall time at 1 ms in its own thread, see :meth:`_start_engine`).

    Raises:
        InputError: a bad peg number, camera fault spec or world.
    """

    def __init__(self, layout: PegLayout, kin: ToolKinematics, seed: int, noise: bool,
                 missing: Sequence[int] = (), camera_fault: str = "", max_input_age_s: float = 0.5,
                 max_consecutive_faults: int = 25, physics: str = "rules"):
        self.layout = layout
        self.physics = str(physics)
        self._kin = kin
        self._seed, self._noise, self._missing = int(seed), bool(noise), list(missing)
        self.max_input_age_s = float(max_input_age_s)
        self.max_consecutive_faults = int(max_consecutive_faults)
        self._lock = threading.Lock()
        self.resets = 0                               # ~reset_scene calls so far (the seed offset)
        self.sim = self._new_scene()
        self.sim.set_camera_faults(parse_camera_faults(camera_fault, self.sim.part_names()))
        self.q: Optional[np.ndarray] = None      # last good arm joints [rad]
        self._q_time = 0.0                        # monotonic time of the last good sample [s]
        self.bad_consecutive = 0
        self.bad_total = 0
        self.error: Optional[str] = None
        self.closed = False
        self.gpo: Optional[int] = None
        self.scans = 0
        self._last_state: Optional[str] = None
        self._last_state_time = -math.inf
        self._engine = None
        if self.physics == "mujoco":
            self._start_engine()

    def _new_scene(self) -> SceneSim:
        return make_scene(self.physics, self.layout, seed=self._seed + self.resets, noise=self._noise,
                          missing=self._missing)

    # ------------------------------------------------------------------ physics engine (world-selection seam)
    def _start_engine(self) -> None:
        """MuJoCo: the engine steps in a thread against wall time; the tool follows the joint samples."""
        from .mujoco_scene import RealTimeStepper

        self._tool_samples: list = []       # [(t_mono, position, quaternion)] of ft_frame, the last two
        self._engine = RealTimeStepper(self.sim, self._tool_target, self._lock)
        self._engine.start()

    def _tool_sample(self, q: np.ndarray, t_mono: float) -> None:
        from .mujoco_scene import pose_to_pq

        (T_ft,) = self._kin.fk(q, ("ft_frame",))
        p, quat = pose_to_pq(T_ft)
        if not self._tool_samples:
            self.sim.place_tool(T_ft)
        self._tool_samples = (self._tool_samples + [(t_mono, p, quat)])[-2:]

    def _tool_target(self, t_mono: float):
        """Tool pose at wall time ``t_mono``: from the previous joint sample to the last one over the
        sample period (one sample behind, smooth), with the gripper command; None without joints or in error."""
        from .mujoco_scene import interpolate_pq

        if self.error or not self._tool_samples:
            return None
        if len(self._tool_samples) == 1:
            _, p, q = self._tool_samples[0]
            return p, q, self.closed
        (t0, p0, q0), (t1, p1, q1) = self._tool_samples
        a = (t_mono - t1) / max(t1 - t0, 1e-4)
        p, q = interpolate_pq(p0, q0, p1, q1, a)
        return p, q, self.closed

    def stop(self) -> None:
        """Stop the engine's thread (MuJoCo); nothing for the rules world."""
        if self._engine is not None:
            self._engine.stop()

    @property
    def missing_pegs(self) -> list[int]:
        """Pegs (1-based) not in the rack (fault injection)."""
        return list(self._missing)

    @property
    def camera_faults(self) -> list[CameraFault]:
        """The camera faults applied from the next scan on."""
        return self.sim.camera_faults

    def part_names(self) -> list[str]:
        """Parts the camera can report (pegs and bar)."""
        return self.sim.part_names()

    def status(self) -> str:
        """``ok``, ``waiting for /joint_states`` or ``error: <reason>``."""
        if self.error:
            return f"error: {self.error}"
        return "ok" if self.q is not None else "waiting for /joint_states"

    # ------------------------------------------------------------------ inputs
    def on_joints(self, names: Sequence[str], positions: Sequence[float], t_mono: float) -> bool:
        """One JointState sample; returns True when it became the last good joints.

        A sample without the six arm joints is another publisher's (the fingers) and
        ignored without counting; one with a NaN or a missing position is bad.
        """
        names = list(names)
        try:
            idx = [names.index(n) for n in ARM_JOINTS]
        except ValueError:
            return False
        with self._lock:
            try:
                q = np.array([positions[i] for i in idx], float)
            except (IndexError, TypeError, ValueError):
                q = np.full(len(ARM_JOINTS), math.nan)
            if not np.all(np.isfinite(q)):
                self.bad_consecutive += 1
                self.bad_total += 1
                if self.bad_consecutive >= self.max_consecutive_faults and not self.error:
                    self.error = f"{self.bad_consecutive} consecutive bad /joint_states (NaN or short)"
                return False
            self.bad_consecutive = 0
            self.q, self._q_time = q, float(t_mono)
            if self._engine is not None:
                self._tool_sample(q, float(t_mono))
            return True

    def on_gripper(self, gACT: int, gPR: int, gOBJ: int, gPO: int) -> None:
        """One gripper status (Robotiq input registers)."""
        with self._lock:
            closed = gripper_closed(gACT, gPR, gOBJ, self.layout.grasp.close_request_min, self.closed)
            changed = closed != self.closed
            self.closed = closed
            self.gpo = int(gPO)
            if changed and self.q is not None and not self.error and self._engine is None:
                # grasp / release now, at the pose the robot holds while the fingers act: the
                # sequence moves on (lift, retract) as soon as it sees this same status, so the
                # next periodic step could already see the robot moving away
                T_tip, T_ft = self._kin.fk(self.q, ("peg_tip", "ft_frame"))
                self.sim.update(T_tip, T_ft, closed)

    def set_camera_faults(self, spec: str) -> list[CameraFault]:
        """Replace the camera faults from the next scan on ('' clears).

        Raises:
            InputError: a bad spec (the faults stay as they were).
        """
        faults = parse_camera_faults(spec, self.sim.part_names())
        with self._lock:
            self.sim.set_camera_faults(faults)
        return faults

    # ------------------------------------------------------------------ services
    def scan(self) -> dict[str, np.ndarray]:
        """One camera scan: T_camera_part of every visible part (noisy, faults applied)."""
        with self._lock:
            self.scans += 1
            return self.sim.scan()

    def restart(self) -> None:
        """Explicit restart: clear the error, wait for fresh joints."""
        with self._lock:
            self.error, self.bad_consecutive, self.q = None, 0, None

    def reset_scene(self) -> dict:
        """Pegs back in the rack (but the missing ones), the next draws; the camera faults stay.

        Reset ``k`` (1, 2, ...) draws noise and grasp residuals from seed ``seed + k``: every run of a
        soak gets its own draws, and the same ones again in the next soak.

        Returns:
            ``{"resets": k, "seed": seed + k, "dropped": <the peg that was in the gripper, or None>,
            "states": {peg: state before the reset}}``.

        Raises:
            InputError: the plant is in error (``restart()`` first: a reset would hide why it stopped).
        """
        with self._lock:
            if self.error:
                raise InputError(f"scene in error ({self.error}): call ~restart first, then ~reset_scene")
            before = self.sim.state()
            self.resets += 1
            faults = self.sim.camera_faults
            self.sim = self._new_scene()
            self.sim.set_camera_faults(faults)
            # the fingers stay as they are: closed ones hold nothing now, only the next closing grasps
            self.sim.gripper_is_closed = self.closed
            self._last_state = None
            if self._engine is not None:
                self._engine.scene, self.sim.stats = self.sim, self._engine
                self._tool_samples = []
        return {"resets": self.resets, "seed": self._seed + self.resets, "dropped": before.get("attached"),
                "states": {n: p.get("state") for n, p in (before.get("pegs") or {}).items()}}

    def fail(self, reason: str) -> None:
        """Put the plant in error (e.g. the node's step raised); the first reason stays."""
        with self._lock:
            self.error = self.error or reason

    # ------------------------------------------------------------------ cycle
    def step(self, t_mono: float) -> PlantOutput:
        """Advance the scene with the last good joints and the gripper state.

        Args:
            t_mono: monotonic wall time [s] (the input age check).
        """
        with self._lock:
            if self.q is not None and not self.error and t_mono - self._q_time > self.max_input_age_s:
                self.error = f"/joint_states older than {self.max_input_age_s:.3f} s"
            wrench = None
            if self.q is not None and not self.error and self._engine is not None:
                wrench = self.sim.wrench_ft.copy()      # the engine's thread judged and measured it
            elif self.q is not None and not self.error:
                T_tip, T_ft = self._kin.fk(self.q, ("peg_tip", "ft_frame"))
                wrench = self.sim.update(T_tip, T_ft, self.closed).copy()
            pegs = [(p.name, p.T_base.copy()) for p in self.sim.pegs]
            state = self.sim.state()
            status = self.status()
            state["status"], state["bad_joint_states"], state["scans"] = status, self.bad_total, self.scans
            text = json.dumps(state, sort_keys=True)
            if text != self._last_state or t_mono - self._last_state_time > STATE_REPUBLISH_S:
                self._last_state, self._last_state_time = text, t_mono
            else:
                text = None
            fingers = None if self.gpo is None else FINGER_STROKE_M * min(self.gpo, 255) / 255.0
        return PlantOutput(wrench, pegs, text, status, fingers)
