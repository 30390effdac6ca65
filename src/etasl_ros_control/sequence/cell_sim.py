"""The simulated peg cell offline: the one harness every offline run drives (no ROS, nothing sleeps).

:class:`CellSim` holds the KR6 model (``q += qdot dt`` at the control period
through ros_control's velocity saturation), the scene simulator (grasp,
contact wrench, camera) and the gripper (open/closed, a fixed action time).
:meth:`CellSim.step` runs one control cycle of a started
:class:`~etasl_ros_control.solver.TaskSolver` and counts what happened to the
command: solver failures and relaxations, saturation events, and the executed
motion's limit exceedances. The hand-written peg task's run
(:mod:`.offline`) and a generated CAD task's run (:mod:`etasl_ros_control.cad.runs.sim_run`)
both drive it. Time is simulated time [s].
"""
from __future__ import annotations

import dataclasses
import time as _time
from typing import Optional

import numpy as np

from ..devices.peg_geometry import load_layout
from ..devices.scene_sim import ToolKinematics, make_scene
from ..kr6 import KR6_HOME_RAD, KR6_URDF_FILE
from ..limits import COMMAND_TOLERANCE, JointLimitsArrays, MotionJudge, VelocityJointSaturation
from ..rotations import homogeneous, matrix_to_quat, quat_to_matrix
from ..solver import StepStatus, TaskSolver
from .pose_filter import average_pose

__all__ = ["CellRunConfig", "CellSim", "average_poses", "PHYSICS_TASK_PARAMS"]

#: the peg task's parameters for a world that judges contact physically (``physics="mujoco"``): the
#: compliant insertion (task docstring, docs/scene.md "Compliant insertion"): slow, force-limited,
#: turning about the tip with the measured moment, ended by the peg's depth or a timeout (a retry)
PHYSICS_TASK_PARAMS = {"compliant_insert": True}


@dataclasses.dataclass
class CellRunConfig:
    """What every offline run on the simulated peg cell shares.

    Attributes:
        peg_set: loose | d9 | h6.
        seed: scene seed (diameters, camera noise, grasp residual).
        noise: camera noise (and the gripper's centring residual) on/off.
        n_scans: camera scans averaged per part pose.
        gripper_time_s: open/close duration [s].
        dt: control period [s].
        task_params: overrides for the task file's globals / DEFAULTS.
        physics: the world that judges contact: ``rules`` (devices/peg_geometry.py's contact
            rule and scene_sim's force formula) or ``mujoco`` (the engine, stepped at its own
            1 ms over each control period, as fast as the CPU goes).
        camera_sigma_mm: per-axis camera position noise per scan [mm] (None: the layout's).
        layout_overrides: top-level sections of config/peg_layout.yaml replaced for this run (campaigns:
            camera noise, friction).
    """

    peg_set: str = "h6"
    seed: int = 1
    noise: bool = True
    n_scans: int = 8
    gripper_time_s: float = 0.57
    dt: float = 0.004
    task_params: dict = dataclasses.field(default_factory=dict)
    physics: str = "rules"
    camera_sigma_mm: Optional[float] = None
    layout_overrides: dict = dataclasses.field(default_factory=dict)


def average_poses(Ts: list[np.ndarray]) -> np.ndarray:
    """Mean of 4x4 poses by the ROS scan's method (:func:`.pose_filter.average_pose`: mean position,
    principal-eigenvector quaternion), so offline and ROS runs average a scan alike."""
    if len(Ts) == 1:
        return Ts[0]
    P = np.array([T[:3, 3] for T in Ts])
    Q = np.array([matrix_to_quat(T[:3, :3]) for T in Ts])
    p, q = average_pose(P, Q)
    return homogeneous(quat_to_matrix(q), p)


class CellSim:
    """The KR6, the scene and the gripper of the peg cell, stepped with a solver (see the module docstring).

    Args:
        cfg: the run's cell settings.
        limits: joint limits in the task's joint order (the saturation and the limit check).
        q0: start joint positions [rad] (default: the KR6 home pose).

    Attributes:
        q [rad], t [s], closed (gripper), wrench (the contact wrench at the F/T frame, [N, N m]),
        failed_solves, relaxed_solves, saturation_events, limit_violations and
        limit_violations_by_kind (position / velocity / acceleration, per cycle and joint),
        compute_s (the solver's update time per cycle [s], wall clock).
    """

    def __init__(self, cfg: CellRunConfig, limits: JointLimitsArrays, q0: Optional[np.ndarray] = None):
        self.cfg = cfg
        self.limits = limits
        layout = load_layout(None, {**cfg.layout_overrides, "peg_set": cfg.peg_set})
        if not cfg.noise:
            layout = dataclasses.replace(layout, grasp=dataclasses.replace(layout.grasp, precision=0.0,
                                                                           tilt_precision=0.0))
        if cfg.camera_sigma_mm is not None:
            layout = dataclasses.replace(layout, camera=dataclasses.replace(
                layout.camera, sigma_position=float(cfg.camera_sigma_mm) * 1e-3))
        self.layout = layout
        self.scene = make_scene(cfg.physics, layout, seed=cfg.seed, noise=cfg.noise, period_s=cfg.dt)
        self.kin = ToolKinematics(KR6_URDF_FILE)
        self.sat = VelocityJointSaturation(limits)
        self.q = np.array(KR6_HOME_RAD if q0 is None else q0, dtype=float)
        self.t = 0.0
        self.closed = False
        self.wrench = np.zeros(6)
        self.failed_solves = 0
        self.relaxed_solves = 0
        self.saturation_events = 0
        #: the motion's limit violations, per cycle, joint and kind (limits.MotionJudge, COMMAND_TOLERANCE)
        self.judge = MotionJudge.for_limits(limits, cfg.dt, COMMAND_TOLERANCE)
        self.compute_s: list[float] = []

    def scan(self) -> dict[str, np.ndarray]:
        """The camera's part poses in the base frame, ``n_scans`` scans averaged, by scene part name."""
        T_bc = self.layout.camera.T_base_camera
        acc: dict[str, list[np.ndarray]] = {}
        for _ in range(max(1, self.cfg.n_scans)):
            for name, T_cp in self.scene.scan().items():
                acc.setdefault(name, []).append(T_bc @ T_cp)
        return {name: average_poses(Ts) for name, Ts in acc.items()}

    def step(self, solver: TaskSolver) -> tuple[np.ndarray, np.ndarray]:
        """One control cycle: the measured wrench in, solve, saturate, move, the scene follows.

        Returns:
            (executed joint velocity [rad/s], T_base_tip: the peg tip's pose after the move).
        """
        dt = self.cfg.dt
        if "netft_data" in solver.input_types:
            solver.set_input("netft_data", self.wrench)
        t0 = _time.perf_counter()
        st = solver.update(self.q, self.t)
        self.compute_s.append(_time.perf_counter() - t0)
        if st == StepStatus.FAILED:
            self.failed_solves += 1
        elif st == StepStatus.RELAXED:
            self.relaxed_solves += 1
        cmd = solver.qdot.copy()
        self.saturation_events += self.sat.enforce(cmd, dt)
        self.q = self.q + cmd * dt
        self.judge.step(self.q, cmd)
        self.t += dt
        T_tip, T_ft = self.kin.fk(self.q, ("peg_tip", "ft_frame"))
        self.wrench = self.scene.update(T_tip, T_ft, self.closed).copy()
        return cmd, T_tip

    def gripper(self, solver: TaskSolver, close: bool, on_step=None) -> None:
        """Open or close the gripper: ``gripper_time_s`` of control cycles (``on_step`` after each)."""
        self.closed = close
        t_end = self.t + self.cfg.gripper_time_s
        while self.t < t_end - 1e-9:
            out = self.step(solver)
            if on_step is not None:
                on_step(*out)

    @property
    def limit_violations(self) -> int:
        return int(self.judge.viol.sum())

    @property
    def limit_violations_by_kind(self) -> dict[str, int]:
        return self.judge.counts()["limit_violations_by_kind"]

    def counters(self) -> dict:
        """What happened to the commands so far (see the class docstring)."""
        return {"failed_solves": self.failed_solves, "relaxed_solves": self.relaxed_solves,
                "saturation_events": self.saturation_events, "limit_violations": self.limit_violations,
                "limit_violations_by_kind": dict(self.limit_violations_by_kind)}
