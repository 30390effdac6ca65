"""Offline peg-in-hole run: the task in TaskSolver + the scene model, no ROS.

Plays the same sequence as :mod:`etasl_ros_control.sequence.peg` in process:
the engine integrates ``q += qdot * dt`` at 250 Hz through the hardware-side
velocity saturation (ros_control's VelocityJointSaturationHandle), the scene
(:class:`~etasl_ros_control.devices.scene_sim.SceneSim`) sees the robot's
``peg_tip`` / ``ft_frame`` poses and the gripper state, and feeds the contact
wrench back to the task's ``netft_data``. The gripper is the Robotiq 2F model
(:class:`~etasl_ros_control.devices.robotiq_sim.GripperModel`, the gripper simulator's, on the
simulated clock; it stops on the peg between its fingers at its diameter, as sim_bridge's, and
closes fully on nothing); the scene reads its status as the scene
simulator does (:func:`~etasl_ros_control.devices.scene_sim.gripper_closed`).

The sequence overlaps as :mod:`.peg` does (docs: README "Cycle time"): the gripper starts closing
on the task's ``fingers_around_i`` event (the peg between the fingers, during the close-in), the
lift starts when the status reports the object (gOBJ 2) and the close-in reached the grasp pose;
the release is sent and the retract starts as soon as the status echoes the opening request (the
fingers open during the retract and the next pick-up line-up; the next close waits for gOBJ 3 at
open); the next scan runs while the robot moves (instantaneous here). The fingers touch the peg a
stroke time after the close (:func:`~etasl_ros_control.devices.robotiq_sim.nominal_stroke_time_s`), well
after the close-in reached the grasp pose: a status reporting the object before the grasp pose aborts the
run (the peg's axial place in the fingers would depend on when the world saw the close). The lift then
waits for the world to hold the peg (``scene.attached``; the MuJoCo world closes its own fingers on that
status and grasps a few ms later), as ``JUDGE_GRASP_i`` waits for the scene on the launch path.

``overlap=False`` runs the at-rest grasp and release instead (close after the close-in, the fixed
``gripper_time_s`` per action, the retract after it): the sequence a generated task's ``SEQUENCE`` runs
(:mod:`etasl_ros_control.cad.runs.sim_run`), to compare tasks like with like.

Time is simulated time [s]; nothing here sleeps. Used to tune the task
(``bench/peg_offline.py``), by ``bench/peg.py`` and by the tests.

What this harness cannot measure is null and listed in ``not_applicable`` (never 0):
there is no RSI link (late replies, late commands, braking replies, freeze figures),
no position guard, no switch latency (monitor switches apply in the firing cycle), and
no robot side apart from the command path (the executed motion *is* the saturated
command, so ``robot_limit_violations`` would only restate ``limit_violations``).
``limit_violations`` counts, per cycle and joint, the executed motion's position,
velocity and acceleration beyond the limits (velocity and acceleration pass the
saturation first, positions do not).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Optional

import numpy as np

from ..kr6 import KR6_HOME_RAD, KR6_JOINTS, KR6_LIMITS_FILE, KR6_URDF_FILE
from ..limits import JointLimitsArrays, load_joint_limits
from ..exceptions import EtaslError
from ..solver import SolverConfig, TaskSolver
from ..task import TaskContext
from ..paths import package_path
from ..taskfile import load_task_file
from ..devices.robotiq import GripperCommand, GripperStatus
from ..devices.robotiq_sim import GripperModel, contact_counts, object_between_fingers
from ..devices.scene_sim import gripper_closed
from .cell_sim import CellRunConfig, CellSim
from .overlap import RELEASE_CLEAR_COUNTS
from .cycle_time import blended_bound_of_run, stage_times, time_breakdown
from .lower_bound import ASSUMPTIONS, gripper_lower_bound, segment_lower_bound
from .lower_bound_topp import ASSUMPTIONS as LB_BLENDED_ASSUMPTIONS

TASK_FILE = package_path("config", "tasks", "peg_in_hole.py")
URDF_FILE = KR6_URDF_FILE
LIMITS_FILE = KR6_LIMITS_FILE
JOINTS = list(KR6_JOINTS)
HOME = np.array(KR6_HOME_RAD)
_NO_RSI = "offline harness: no RSI link"
#: figures this harness does not have (null in its results and reports, with these reasons)
NOT_APPLICABLE = {
    "late_rsi_replies": _NO_RSI, "late_rsi_replies_robot_clock": _NO_RSI, "late_rsi_replies_host_clock": _NO_RSI,
    "freeze_credited_cycles": _NO_RSI, "host_late_not_explained_by_freeze": _NO_RSI, "late_commands": _NO_RSI,
    "braking_replies": _NO_RSI, "braking_replies_by_cause": _NO_RSI,
    "guard_events": "offline harness: no position guard in its command path",
    "robot_limit_violations": "offline harness: no robot side apart from the command path (see limit_violations)",
    "robot_limit_violations_by_cause": "offline harness: no robot side",
    "robot_limit_violations_by_joint": "offline harness: no robot side",
    "rt_policies": "offline harness: one process in simulated time, nothing real-time",
    "switch_latency_ms": "offline harness: monitor switches apply in the firing cycle (in-engine)",
}


@dataclasses.dataclass
class OfflineConfig(CellRunConfig):
    """One offline run of the hand-written peg task (fields of :class:`CellRunConfig` plus these).

    Attributes:
        speed: task ``speed`` input.
        n_pegs: pegs to insert (1..5).
        event_timeout_s: simulated time a stage may take before the run aborts [s].
        max_retries: insertions retried from line-up after a force cap.
        record: keep per-cycle samples (for plots).
        stop_at_s: request a stop at this simulated time (fault test); None = never.
        hole_bias_m: offset [m] (base frame) added to the measured bar position in the
            first ``bias_scans`` scans (a bad camera estimate; fault tests).
        bias_scans: how many scans get ``hole_bias_m``.
        overlap: the overlapped gripper (module docstring); False: at rest, ``gripper_time_s`` each.
        grasp_timeout_s: simulated time [s] the world may take to hold the peg after the object status.
    """

    speed: float = 1.0
    n_pegs: int = 5
    event_timeout_s: float = 15.0
    max_retries: int = 1
    record: bool = True
    stop_at_s: Optional[float] = None
    hole_bias_m: tuple = (0.0, 0.0, 0.0)
    bias_scans: int = 0
    overlap: bool = True
    grasp_timeout_s: float = 1.0


def make_solver(task_params: dict | None = None, dt: float = 0.004,
                config: SolverConfig | None = None) -> tuple[TaskSolver, JointLimitsArrays]:
    """Load the peg task for the KR6 and compile it."""
    with open(URDF_FILE) as fh:
        urdf = fh.read()
    ctx = TaskContext(JOINTS, robot_description=urdf, name="etasl_controller_cmd")
    load_task_file(ctx, TASK_FILE, task_params=dict(task_params or {}))
    limits = JointLimitsArrays.from_limits(load_joint_limits(JOINTS, LIMITS_FILE))
    return TaskSolver(ctx, limits, dt=dt, config=config), limits


class Recorder:
    """Per-cycle samples of a run (preallocated growth by lists; offline only)."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.q: list[np.ndarray] = []
        self.qdot: list[np.ndarray] = []
        self.tip: list[np.ndarray] = []
        self.wrench: list[np.ndarray] = []
        self.groups: list[tuple[float, str]] = []     # (t, space-separated active groups) on change
        self.events: list[tuple[float, str]] = []


class OfflinePegRun:
    """One simulated run of the whole sequence (see module docstring)."""

    MOTION_GROUPS = ("pickup_lineup", "pickup_closein", "lift", "insertion_lineup", "insert", "retract", "home")

    def __init__(self, cfg: OfflineConfig, solver: TaskSolver | None = None,
                 limits: JointLimitsArrays | None = None):
        self.cfg = cfg
        tp = dict(cfg.task_params)
        tp.setdefault("n_pegs", cfg.n_pegs)
        if solver is None:
            solver, limits = make_solver(tp, cfg.dt)
        self.solver, self.limits = solver, limits
        self.cell = CellSim(cfg, limits)
        self.rec = Recorder()
        self.max_force = 0.0
        self.gripper_strokes: list[tuple[float, float]] = []
        self._groups_version = -1
        self._pending: list[str] = []
        self.segments: list[dict[str, Any]] = []
        self._seg_start: Optional[tuple[float, np.ndarray, str]] = None
        self.abort_reason = ""
        self._scans = -1
        self._tip_p: Optional[np.ndarray] = None
        self._T_tip: Optional[np.ndarray] = None
        self.contacts, self.search_time, self.search_path = 0, 0.0, 0.0    # per peg (force-guided search)
        self._peg = 1
        self.grip = GripperModel(activation_time_s=0.0, clock=lambda: self.cell.t, object_at=self._object_at)
        self.grip.apply(GripperCommand(rACT=1, rGTO=1, rPR=0, rSP=255, rFR=100))
        self.status: GripperStatus = self.grip.status()
        self.states: list[tuple[float, str]] = []
        self._tq: list[tuple[float, np.ndarray]] = []
        # a reused solver: every group off, defaults back
        ok, _ = self.solver.activate_cmd("-pickup* -lift* -insert* -retract* -home -hold")
        self.solver.stats["group_switches"] = 0

    # the cell's state, for callers and tests
    scene = property(lambda self: self.cell.scene)
    layout = property(lambda self: self.cell.layout)
    q = property(lambda self: self.cell.q)
    t = property(lambda self: self.cell.t)

    # ------------------------------------------------------------- world
    def _scan_inputs(self) -> None:
        """Average ``n_scans`` camera scans into the task's peg and block frames (base frame)."""
        self._scans += 1
        for name, T in self.cell.scan().items():
            if name == "bar":
                if self._scans < self.cfg.bias_scans:
                    T = T.copy()
                    T[:3, 3] += np.asarray(self.cfg.hole_bias_m, float)
                self.solver.set_input("block_frame", T)
            else:
                i = int(name.split("_")[1])
                self.solver.set_input(f"peg{i}_frame", T)

    def _object_at(self) -> Optional[float]:
        """Finger position [counts] at which the fingers touch a peg between them (None: no peg there).

        The same geometry as the ROS path's sim_bridge: the gripper sees the peg at the tool, not the
        peg the sequence meant to pick."""
        if self._T_tip is None:
            return None
        g = self.layout.grasp
        c = object_between_fingers(self.scene.state()["pegs"], self._T_tip, g.lateral_tolerance, g.axial_tolerance)
        return None if math.isnan(c) else c

    def _step(self) -> None:
        s, cell = self.solver, self.cell
        if self.cfg.overlap:      # at rest, _gripper sets cell.closed for the fixed stroke time
            st = self.status = self.grip.status()
            cell.closed = gripper_closed(st.gACT, st.gPR, st.gOBJ, self.layout.grasp.close_request_min, cell.closed)
        p_before = self._tip_p
        cmd, T_tip = cell.step(s)
        self._tq.append((self.t, self.q.copy()))
        self._tip_p = T_tip[:3, 3].copy()
        self._T_tip = T_tip
        if s.active_groups and any(g.startswith("global.search_") for g in s.active_groups):
            self.search_time += cell.cfg.dt
            if p_before is not None:
                self.search_path += float(np.linalg.norm(self._tip_p - p_before))
        if self.scene.attached is not None and s.active_groups and any(
                g.startswith("global.insert_") for g in s.active_groups):
            self.max_force = max(self.max_force, float(np.linalg.norm(cell.wrench[:3])))
        if s.groups_version != self._groups_version:
            self._groups_version = s.groups_version
            self._on_groups(" ".join(g[7:] for g in s.active_groups if g != "global"))
        for e in s.events:
            if "+global.search_" in e:
                self.contacts += 1
            self._pending.append(e)
            self.rec.events.append((self.t, e))
        if self.cfg.record:
            self.rec.t.append(self.t)
            self.rec.q.append(self.q.copy())
            self.rec.qdot.append(cmd)
            self.rec.tip.append(T_tip[:3, 3].copy())
            self.rec.wrench.append(cell.wrench.copy())

    def _on_groups(self, active: str) -> None:
        self.rec.groups.append((self.t, active))
        if self._seg_start is not None:
            t0, q0, name = self._seg_start
            self.segments.append({"group": name, "t0": t0, "t1": self.t, "q0": q0, "q1": self.q.copy()})
            self._seg_start = None
        motion = [g for g in active.split() if g.rsplit("_", 1)[0] in self.MOTION_GROUPS or g == "home"]
        if motion:
            self._seg_start = (self.t, self.q.copy(), motion[0])

    def _activate(self, cmd: str) -> None:
        ok, err = self.solver.activate_cmd(cmd)
        if not ok:
            raise EtaslError(f"activate_cmd '{cmd}' refused: {err}")
        self._pending.clear()

    def _wait(self, payloads: tuple[str, ...], timeout_s: float | None = None) -> str:
        """Step until one of ``payloads`` is published; '' on timeout/stop."""
        t_end = self.t + (timeout_s or self.cfg.event_timeout_s)
        while self.t < t_end:
            while self._pending:
                e = self._pending.pop(0)
                if e in payloads:
                    return e
            if self.cfg.stop_at_s is not None and self.t >= self.cfg.stop_at_s:
                self.abort_reason = "stop requested"
                return ""
            self._step()
        self.abort_reason = f"timeout waiting for {payloads[0]!r}"
        return ""

    def _grip_send(self, close: bool, peg: int) -> None:
        """Send an open/close request (rPR 255 / 0) for peg ``peg``; the stroke goes to the stop-and-go bound."""
        d = self.scene.state()["pegs"].get(f"peg_{peg}", {}).get("diameter_m")
        if d:
            c = contact_counts(float(d))
            self.gripper_strokes.append((0.0, c) if close else (c, 0.0))
        self._peg = peg
        self.states.append((self.t, f"{'CLOSE' if close else 'RELEASE'}_{peg}"))
        self.grip.apply(GripperCommand(rACT=1, rGTO=1, rPR=255 if close else 0, rSP=255, rFR=100))

    def _grip_wait(self, done, what: str, timeout_s: float = 5.0) -> bool:
        """Step until the gripper status satisfies ``done(status)``; False (abort reason set) on timeout."""
        t_end = self.t + timeout_s
        while not done(self.status):
            if self.t >= t_end:
                self.abort_reason = f"gripper timeout while {what}"
                return False
            self._step()
        return True

    # ------------------------------------------------------------- sequence
    def run(self) -> dict[str, Any]:
        """Run the sequence; returns the result dict (see :func:`summarise`)."""
        s, cfg = self.solver, self.cfg
        s.set_input("speed", cfg.speed)
        s.start(self.q, 0.0)
        self._tq_q0 = self.q.copy()
        self._on_groups("")
        pegs = []
        ok_all = True
        for i in range(1, cfg.n_pegs + 1):
            t_peg = self.t
            self.max_force = 0.0
            self.contacts, self.search_time, self.search_path = 0, 0.0, 0.0
            res = {"peg": i, "inserted": False, "retries": 0}
            self._scan_inputs()
            if i == 1:
                self._activate(f"+global.pickup_lineup_{i}")
            ok = self._grasp(i) if cfg.overlap else self._grasp_at_rest(i)
            ok = ok and self._lift_and_insert(i, res) and self._release_and_retract(i)
            pegs.append(self._peg_result(res, t_peg))
            if not ok:
                ok_all = False
                break
        if ok_all:
            if not self._wait(("-global.home +global.hold",)):
                ok_all = False
        if not ok_all:
            self._activate("-pickup* -lift* -insert* -retract* -home +hold")
            self._brake()
        return self.summarise(pegs, ok_all)

    def _lift_and_insert(self, i: int, res: dict) -> bool:
        """Lift, line up and insert peg i; a force cap (or a search that gives up) retries from the line-up."""
        self._activate(f"-global.hold +global.lift_{i}")
        done = f"-global.insert_{i} +global.hold"
        capped = f"-global.insert_{i} +global.insertion_lineup_{i}"
        gave_up = f"-global.search_{i} +global.insertion_lineup_{i}"    # the search's retry
        while True:
            e = self._wait((done, capped, gave_up))
            if e not in (capped, gave_up):
                return bool(e)
            res["retries"] += 1
            if res["retries"] > self.cfg.max_retries:
                self._activate(f"-global.insertion_lineup_{i} -global.insert_{i} +global.hold")
                self.abort_reason = f"force cap exceeded twice on peg {i}"
                return False
            self._scan_inputs()

    def _release_and_retract(self, i: int) -> bool:
        """Release peg i and retract (towards the next pick-up line-up when the task chains it)."""
        s = self.solver
        if self.cfg.overlap:
            # the retract starts on the status echoing the opening request (the scene lets go there) with
            # the fingers off the peg (overlap.RELEASE_CLEAR_COUNTS)
            po0 = self.status.gPO
            self._grip_send(False, i)
            if not self._grip_wait(lambda st: st.gPR == 0 and (st.gPO <= po0 - RELEASE_CLEAR_COUNTS or st.gOBJ != 0),
                                   "opening"):
                return False
            self._step()
        else:
            self._gripper(False, i)
        chained = f"global.pickup_lineup_{i + 1}" in s.groups
        nxt = f"-global.retract_{i} +global.pickup_lineup_{i + 1}" if chained \
            else f"-global.retract_{i} +global.home"
        self._activate(f"-global.hold +global.retract_{i}")
        if not self._wait((nxt,)):
            return False
        if chained and i == self.cfg.n_pegs:   # the task has more pegs than this run inserts
            self._activate(f"-global.pickup_lineup_{i + 1} +global.home")
        return True

    def _grasp(self, i: int) -> bool:
        """Close on peg i while the close-in runs: start on ``fingers_around_i`` (the gripper fully open by
        then: gOBJ 3 at rPR 0), end when the status reports the object (gOBJ 2) after the close-in reached
        the grasp pose, and the world holds the peg."""
        grasp_pose = f"-global.pickup_closein_{i} +global.hold"
        if not self._wait((f"fingers_around_{i}",)):
            return False
        if not self._grip_wait(lambda st: st.gPR == 0 and st.gOBJ == 3, "opening"):
            return False
        self._grip_send(True, i)
        self.status = self.grip.status()
        at_pose = [False]

        def closed(st) -> bool:
            at_pose[0] = at_pose[0] or grasp_pose in self._pending
            return st.gPR == 255 and st.gOBJ != 0
        if not self._grip_wait(closed, "closing"):
            return False
        if self.status.gOBJ != 2:
            self.abort_reason = f"gripper closed without an object (gOBJ {self.status.gOBJ})"
            return False
        if not at_pose[0]:
            self.abort_reason = (f"the fingers touched peg {i} before the close-in reached the grasp pose "
                                 "(the peg's axial place in the fingers would be undefined)")
            return False
        if not self._wait((grasp_pose,)):
            return False
        return self._world_holds(i)

    def _world_holds(self, i: int) -> bool:
        """Step until the world holds peg i (the scene decides the grasp), at most ``grasp_timeout_s``."""
        t_end = self.t + self.cfg.grasp_timeout_s
        while self.scene.attached is None and self.t < t_end:
            self._step()
        held = self.scene.attached
        if held is None or held.name != f"peg_{i}":
            self.abort_reason = f"scene: peg_{i} not in the gripper after closing (attached: {held and held.name})"
            return False
        return True

    def _grasp_at_rest(self, i: int) -> bool:
        """The at-rest grasp: close after the close-in reached the grasp pose, for ``gripper_time_s``."""
        return bool(self._wait((f"-global.pickup_closein_{i} +global.hold",))) and self._gripper(True, i)

    def _gripper(self, close: bool, peg: int) -> bool:
        """At rest: close or open for the fixed ``gripper_time_s`` (the stroke goes to the stop-and-go bound)."""
        d = self.scene.state()["pegs"].get(f"peg_{peg}", {}).get("diameter_m")
        if d:
            c = contact_counts(float(d))
            self.gripper_strokes.append((0.0, c) if close else (c, 0.0))
        self.cell.closed = close
        t_end = self.t + self.cfg.gripper_time_s
        while self.t < t_end - 1e-9:
            self._step()
        if close and self.scene.attached is None:
            self.abort_reason = "gripper closed without an object"
            return False
        return True

    def _blended_bound(self) -> dict[str, Any]:
        """:func:`~.cycle_time.blended_bound_of_run` of this run (the makespan from 0 to now)."""
        if len(self._tq) < 3:
            return {"lb_blended_s": None, "lb_blended_unmeasured": "fewer than 3 cycles"}
        pegs = self.scene.state()["pegs"]
        diam = {i: float(pegs[f"peg_{i}"]["diameter_m"]) for i in range(1, 6)
                if (pegs.get(f"peg_{i}") or {}).get("diameter_m")}
        t = np.array([a for a, _ in self._tq])
        q = np.array([b for _, b in self._tq])
        return blended_bound_of_run(np.concatenate([[0.0], t]), np.vstack([self._tq_q0, q]), self.rec.groups,
                                    self.rec.events, self.limits.max_velocity, self.limits.max_acceleration,
                                    self.cell.kin, diam, TASK_FILE, self.cfg.task_params, self.cfg.speed)

    def _brake(self) -> None:
        for _ in range(int(0.5 / self.cfg.dt)):
            self._step()

    def _peg_result(self, res: dict, t_peg: float) -> dict:
        st = self.scene.state()["pegs"].get(f"peg_{res['peg']}", {})
        lat = st.get("lateral_error_at_entry_m")
        de = st.get("depth_error_m")
        res.update(inserted=bool(st.get("passed", False)), time_s=self.t - t_peg,
                   lateral_error_mm=None if lat is None else lat * 1e3,
                   depth_error_mm=None if de is None else de * 1e3,
                   max_force_n=self.max_force, state=st.get("state"), jams=st.get("jams", 0),
                   collisions=st.get("collisions", 0), contacts=self.contacts, search_time_s=self.search_time,
                   search_path_mm=self.search_path * 1e3)
        return res

    def summarise(self, pegs: list[dict], ok: bool) -> dict[str, Any]:
        lim = self.limits
        lb_motion = 0.0
        for seg in self.segments:
            seg["lower_bound_s"] = segment_lower_bound(seg["q0"], seg["q1"], lim.max_velocity, lim.max_acceleration)
            lb_motion += seg["lower_bound_s"]
        lb = lb_motion + gripper_lower_bound(self.gripper_strokes)
        comp = np.array(self.cell.compute_s) * 1e3 if self.cell.compute_s else None
        c = self.cell.counters()
        blended = self._blended_bound()
        return {
            "harness": "offline (in-process TaskSolver + SceneSim, no ROS)",
            "succeeded": bool(ok and len(pegs) == self.cfg.n_pegs and all(p["inserted"] for p in pegs)),
            "abort_reason": self.abort_reason,
            "peg_set": self.cfg.peg_set, "seed": self.cfg.seed, "noise": self.cfg.noise, "speed": self.cfg.speed,
            "world": self.cfg.physics, "engine_version": getattr(self.scene, "engine_version", None),
            "pegs": pegs,
            "makespan_s": self.t,
            "lower_bound_s": lb,
            "lb_ratio": self.t / lb if lb > 0 else None,
            "lb_assumptions": list(ASSUMPTIONS),
            "lb_blended_s": blended.get("lb_blended_s"),
            "lb_blended_ratio": (self.t / blended["lb_blended_s"] if blended.get("lb_blended_s") else None),
            "lb_blended_assumptions": list(LB_BLENDED_ASSUMPTIONS),
            "lb_blended_pieces": {k: blended.get(k) for k in ("motion_s", "spans", "lb_blended_unmeasured",
                                                                  "topp_sd_max", "topp_grid_stride", "topp_sd_ends", "topp_end_allowance_s")
                                  if k in blended},
            "time_breakdown_s": time_breakdown(self.rec.groups, 0.0, self.t),
            "time_by_stage_s": stage_times(self.rec.groups, 0.0, self.t),
            "limit_violations": c["limit_violations"],
            "limit_violations_by_kind": c["limit_violations_by_kind"],
            "saturation_events": c["saturation_events"],
            "failed_solves": c["failed_solves"],
            "relaxed_solves": c["relaxed_solves"],
            "not_applicable": dict(NOT_APPLICABLE),
            "sources": {"limit_violations": "offline: executed motion (q += saturated qdot dt) against the limits",
                        "saturation_events": "offline: VelocityJointSaturation on the solver's command",
                        "relaxed_solves": "offline: TaskSolver steps with status RELAXED",
                        "failed_solves": "offline: TaskSolver steps with status FAILED"},
            "cycle_compute_ms": ({"p50": float(np.percentile(comp, 50)), "p99": float(np.percentile(comp, 99)),
                                  "max": float(comp.max())} if comp is not None else
                                 {"p50": None, "p99": None, "max": None}),
            "switch_latency_ms": {"p50": None, "max": None, "n": None, "unmatched": None, "over_limit": None},
            "segments": [{"group": s["group"], "duration_s": s["t1"] - s["t0"],
                          "lower_bound_s": s["lower_bound_s"]} for s in self.segments],
        }


def run_offline(cfg: OfflineConfig | None = None, **kw: Any) -> tuple[dict[str, Any], OfflinePegRun]:
    """Convenience: build and run; returns (summary, run) (the run keeps the recorder)."""
    cfg = cfg or OfflineConfig(**kw)
    run = OfflinePegRun(cfg)
    return run.run(), run
