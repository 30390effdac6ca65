"""The peg scene judged by MuJoCo (ROS-free): :class:`SceneSim`'s interface, the engine's poses and contacts.

:class:`MujocoScene` keeps what :class:`scene_sim.SceneSim` has that is not physics (the
parts and their drawn diameters, the camera and its faults, the state JSON) and replaces
the contact rule and the force formula by the engine (:mod:`mujoco_world`): the tool
follows the robot's ``ft_frame`` (interpolated over the engine steps), the fingers close
by force and hold the peg by friction, and every judgement comes from the engine's poses
and contacts:

* grasped: the closed fingers touch a peg with both fingers (attach); a held peg that
  loses both fingers' contact while closed is ``dropped``.
* entry: the first judgement with the tip below the entry plane of a hole records the
  lateral error at entry (radial offset of the tip from the hole axis) and the hole.
* collided: the peg touches the bar with its tip not below the entry plane.
* jammed: the peg is in the hole (tip deeper than the chamfer, short of the bottom),
  touches the bar, and the tool has pushed ``jam_slip_m`` further than the peg went
  (the peg slips in the fingers: it is stuck) or the bar pushes back with more than
  ``jam_force_n``.
* bottomed: tip at the hole depth; sliding otherwise.
* at release (gripper opens) the peg's state and pass are judged as in the rules
  world (:func:`peg_geometry.insertion_passed` on the engine's figures at that moment);
  the engine then keeps moving it (a released peg falls to the bottom of its hole).

The wrench is the F/T site's, the tool's own weight taken out (see
:meth:`MujocoWorld.tool_wrench_ft`).

:class:`RealTimeStepper` runs the engine against wall time at its step (<= 1 ms) in a
thread of the scene simulator's process, with catch-up steps; a step that runs more than
``late_after_s`` (4 ms, one control period) behind its wall-clock slot counts as late.

Units: m, rad, s, N, N*m.
"""
from __future__ import annotations

import math
import threading
import time
from typing import Callable, Optional, Sequence

import numpy as np

from .mujoco_world import FT_TO_TIP_M, MujocoWorld, PhysicsParams, engine_version
from .peg_geometry import ContactState, PegLayout, insertion_depth, tilt_angle
from .scene_sim import SceneSim

__all__ = ["MujocoScene", "RealTimeStepper", "steal_time_s", "interpolate_pq", "pose_to_pq"]


def steal_time_s() -> Optional[float]:
    """Steal time [s] summed over the CPUs since boot (/proc/stat), None where unreadable."""
    try:
        with open("/proc/stat", encoding="ascii") as f:
            fields = f.readline().split()
        import os

        return int(fields[8]) / float(os.sysconf("SC_CLK_TCK"))
    except (OSError, IndexError, ValueError):
        return None


def pose_to_pq(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position [m], unit quaternion w, x, y, z) of a 4x4 pose."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(T[:3, :3]).reshape(9))
    return T[:3, 3].copy(), q


def interpolate_pq(p0, q0, p1, q1, a: float) -> tuple[np.ndarray, np.ndarray]:
    """Pose between (p0, q0) (a = 0) and (p1, q1) (a = 1): linear position, normalised-lerp quaternion."""
    if a >= 1.0:
        return p1, q1
    if a <= 0.0:
        return p0, q0
    if float(np.dot(q0, q1)) < 0.0:
        q1 = -q1
    q = (1.0 - a) * q0 + a * q1
    return (1.0 - a) * p0 + a * p1, q / np.linalg.norm(q)


class MujocoScene(SceneSim):
    """:class:`SceneSim` with the engine as the judge (see the module docstring).

    Args:
        layout, seed, noise, missing: as :class:`SceneSim` (same draws).
        params: engine settings.
        period_s: time one :meth:`update` advances the engine [s] (the control period).
        jam_slip_m: tool travel beyond the peg's [m] that makes a peg in the hole jammed.
        jam_force_n: bar reaction [N] that makes a peg in the hole jammed.
    """

    world_name = "mujoco"

    def __init__(self, layout: PegLayout, seed: Optional[int] = None, noise: Optional[bool] = None,
                 missing: Sequence[int] = (), params: PhysicsParams = PhysicsParams(), period_s: float = 0.004,
                 jam_slip_m: float = 1.0e-3, jam_force_n: float = 150.0):
        super().__init__(layout, seed=seed, noise=noise, missing=missing)
        self.params = params
        self.period_s = float(period_s)
        self.jam_slip_m, self.jam_force_n = float(jam_slip_m), float(jam_force_n)
        self.world = MujocoWorld(layout, [h.diameter for h in self.holes], [p.diameter for p in self.pegs],
                                 [p.T_base for p in self.pegs], params,
                                 present=[p.state != "missing" for p in self.pegs])
        self.engine_version = engine_version()
        self._T_ft: Optional[np.ndarray] = None
        self._closed_cmd = False
        self._axial_grasp = 0.0          # peg tip's depth along the tool z below the peg_tip site at attach [m]
        self._lost_pads = 0
        self.max_bar_force_n = 0.0
        self.stats: Optional[RealTimeStepper] = None

    # ------------------------------------------------------------------ engine
    def physics_step(self, pos: np.ndarray, quat: np.ndarray, closed: bool) -> None:
        """One engine step with the tool's ft_frame at ``pos`` [m], ``quat`` (w, x, y, z) and the fingers
        commanded ``closed``."""
        self.world.set_tool_pq(pos, quat)
        self.world.set_grip(closed)
        self._closed_cmd = closed
        self.world.step()

    def place_tool(self, T_base_ft: np.ndarray) -> None:
        """Put the tool at ``T_base_ft`` at rest (the first pose, or a reset)."""
        self.world.set_tool(T_base_ft, teleport=True)
        self._T_ft = T_base_ft

    def update(self, T_base_tip: np.ndarray, T_base_ft: np.ndarray, closed: bool,
               dt: Optional[float] = None) -> np.ndarray:
        """Advance the engine by ``dt`` (default ``period_s``), the tool moving linearly to ``T_base_ft``, and
        judge (see :meth:`judge`). Returns the wrench on the tool in ft_frame (also ``wrench_ft``)."""
        n = max(1, int(round((self.period_s if dt is None else dt) / self.params.timestep)))
        if self._T_ft is None:
            self.place_tool(T_base_ft)
        p0, q0 = pose_to_pq(self._T_ft)
        p1, q1 = pose_to_pq(T_base_ft)
        for k in range(1, n + 1):
            p, q = interpolate_pq(p0, q0, p1, q1, k / n)
            self.physics_step(p, q, closed)
        self._T_ft = T_base_ft
        return self.judge()

    # ------------------------------------------------------------------ judging
    def judge(self) -> np.ndarray:
        """Peg poses, grasp, contact state and the wrench from the engine's present state."""
        w = self.world
        contacts = w.contacts()
        for i, p in enumerate(self.pegs):
            if p.state != "missing":
                p.T_base = w.peg_pose(i)
        closed = self._closed_cmd
        if closed and self.attached is None:
            self._attach(contacts)
        elif not closed and self.gripper_is_closed:
            self._release()
        self.gripper_is_closed = closed
        if self.attached is not None:
            i = self.pegs.index(self.attached)
            c = contacts[i]
            self._lost_pads = 0 if (c["pad_l"] or c["pad_r"]) else self._lost_pads + 1
            if self._lost_pads >= 3:
                self._drop()
            else:
                self._contact_state(c)
        self.wrench_ft[:] = w.tool_wrench_ft()
        R = w.tool_pose()[:3, :3]
        self.wrench_base[:3], self.wrench_base[3:] = R @ self.wrench_ft[:3], R @ self.wrench_ft[3:]
        return self.wrench_ft

    def _tip_site(self) -> np.ndarray:
        T = self.world.tool_pose()
        return T[:3, 3] + FT_TO_TIP_M * T[:3, 2]

    def _axial_in_tool(self, peg) -> float:
        T = self.world.tool_pose()
        return float(np.dot(peg.T_base[:3, 3] - (T[:3, 3] + FT_TO_TIP_M * T[:3, 2]), T[:3, 2]))

    def _attach(self, contacts: list[dict]) -> None:
        for i, p in enumerate(self.pegs):
            if p.state != "missing" and contacts[i]["pad_l"] and contacts[i]["pad_r"]:
                self.attached = p
                p.state, p.hole, p.passed = "grasped", None, False
                p.lateral_at_entry = p.depth = p.tilt = math.nan
                self._axial_grasp = self._axial_in_tool(p)
                self._lost_pads = 0
                self.events.append(f"attach {p.name}")
                return

    def _release(self) -> None:
        """The rules world's release judgement, but passed is the engine's: in the hole at release and
        the depth error within tolerance (the engine, not a lateral bound, decided that it got in)."""
        peg, hole = self.attached, self._hole
        ins = self.layout.insertion
        if (peg is not None and hole is not None and self.contact == ContactState.JAMMED
                and abs(peg.depth - ins.depth_target) <= ins.depth_tolerance):
            # at the target depth the peg is in: a tight fit's wall forces (the jam rule's bar force) while
            # it is held are no jam of a peg that got there (it stays there when released)
            self.contact = ContactState.SLIDING
        super()._release()
        if peg is not None and peg.state == "inserted" and hole is not None:
            ins = self.layout.insertion
            peg.passed = abs(peg.depth - ins.depth_target) <= ins.depth_tolerance

    def _drop(self) -> None:
        p = self.attached
        p.state = "dropped"
        self.events.append(f"dropped {p.name} (slipped out of the fingers)")
        self.attached = None
        self.contact, self._hole = ContactState.FREE, None

    def _contact_state(self, c: dict) -> None:
        """Contact state of the held peg from its pose and contacts (module docstring)."""
        peg, ins = self.attached, self.layout.insertion
        p, z = peg.T_base[:3, 3], peg.T_base[:3, 2]
        hole = self._hole
        if hole is None:
            hole, _ = self._candidate_hole(p, z, peg.diameter)
        touching = c["bar"] > 0
        self.max_bar_force_n = max(self.max_bar_force_n, c["bar_force_n"])
        if hole is None:
            self._set_contact(ContactState.COLLIDED if touching else ContactState.FREE, peg, "bar")
            return
        p_h, z_h = hole.T_base[:3, 3], hole.T_base[:3, 2]
        depth = insertion_depth(p, p_h, z_h)
        e = (p - p_h) - depth * z_h
        if depth <= 0.0:
            if self._hole is not None and not touching:
                self.events.append(f"recovered {peg.name} {hole.name}")
                self._hole = None
            self._set_contact(ContactState.COLLIDED if touching else ContactState.FREE, peg, hole.name)
            return
        lateral = float(np.linalg.norm(e))
        if self._hole is None:
            self._hole = hole
            peg.hole, peg.lateral_at_entry = hole.name, lateral
        peg.depth, peg.tilt = depth, tilt_angle(z, z_h)
        slip = self._axial_in_tool(peg) - self._axial_grasp     # < 0: the tool went further than the peg
        c_rad = 0.5 * (hole.diameter - peg.diameter)
        if depth <= ins.chamfer:
            # in the chamfer zone: beyond both chamfers (peg's and hole's) and the clearance the tip
            # rests on the bar's edge
            blocked = touching and lateral > c_rad + 2.0 * ins.chamfer
            st = ContactState.COLLIDED if blocked else ContactState.SLIDING
        elif depth >= ins.hole_depth - 1e-4:
            st = ContactState.BOTTOMED
        elif touching and (-slip > self.jam_slip_m or c["bar_force_n"] > self.jam_force_n):
            st = ContactState.JAMMED
        else:
            st = ContactState.SLIDING
        self._set_contact(st, peg, hole.name)

    def _set_contact(self, st: ContactState, peg, where: str) -> None:
        if st == self.contact:
            return
        if st == ContactState.COLLIDED:
            peg.collisions += 1
            self.events.append(f"collided {peg.name} {where}")
        elif st == ContactState.JAMMED:
            peg.jams += 1
            self.events.append(f"jammed {peg.name} {where}")
        self.contact = st

    def state(self) -> dict:
        """:meth:`SceneSim.state` plus the world, the engine version and the real-time figures."""
        out = super().state()
        out["world"], out["engine_version"] = self.world_name, self.engine_version
        out["max_bar_force_n"] = self.max_bar_force_n
        out["physics"] = self.stats.summary() if self.stats is not None else None
        return out


class RealTimeStepper:
    """Steps a :class:`MujocoScene` against wall time in a thread (see the module docstring).

    Args:
        scene: the scene.
        tool_target: callable(t_mono) -> (position [m], quaternion (w, x, y, z), closed) of the
            tool's ft_frame at wall time ``t_mono`` [s], or None (no joints yet: the engine waits).
        lock: held around each step and judgement (the plant's lock).
        judge_every: engine steps between judgements.
        late_after_s: a step this far behind its slot is late [s].
        clock: monotonic clock [s].
    """

    def __init__(self, scene: MujocoScene, tool_target: Callable, lock: threading.Lock, judge_every: int = 4,
                 late_after_s: float = 0.004, clock: Callable[[], float] = time.monotonic):
        self.scene, self._target, self._lock = scene, tool_target, lock
        self.dt = scene.params.timestep
        self.judge_every, self.late_after_s, self._clock = int(judge_every), float(late_after_s), clock
        self.steps = 0
        self.late_steps = 0
        self.max_behind_s = 0.0
        self._dur = np.zeros(100000)
        self._steal0 = steal_time_s()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        scene.stats = self

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="mujoco_stepper", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        t_slot = None
        while not self._stop.is_set():
            now = self._clock()
            if self._target(now) is None:           # no joints yet / plant in error: the engine waits
                t_slot = None
                time.sleep(self.dt)
                continue
            t_slot = now if t_slot is None else t_slot
            while t_slot <= now and not self._stop.is_set():      # catch up with wall time
                t0 = time.perf_counter()
                with self._lock:
                    target = self._target(t_slot)
                    if target is not None:
                        self.scene.physics_step(*target)
                        if self.steps % self.judge_every == 0:
                            self.scene.judge()
                self._dur[self.steps % len(self._dur)] = time.perf_counter() - t0
                behind = self._clock() - t_slot
                self.max_behind_s = max(self.max_behind_s, behind)
                self.late_steps += behind > self.late_after_s
                self.steps += 1
                t_slot += self.dt
            delay = t_slot - self._clock()
            if delay > 0:
                time.sleep(delay)

    def summary(self) -> dict:
        """steps, late steps, step duration p50/p99 [ms], the worst lag [ms] and the steal time [s] since start."""
        n = min(self.steps, len(self._dur))
        d = self._dur[:n] * 1e3
        s1 = steal_time_s()
        return {"timestep_s": self.dt, "steps": self.steps, "physics_late_steps": self.late_steps,
                "late_after_s": self.late_after_s,
                "step_p50_ms": float(np.percentile(d, 50)) if n else None,
                "step_p99_ms": float(np.percentile(d, 99)) if n else None,
                "max_behind_ms": self.max_behind_s * 1e3,
                "steal_s": None if s1 is None or self._steal0 is None else s1 - self._steal0}
