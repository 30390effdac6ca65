"""Simulated peg cell (ROS-free): parts, camera, grasp, contact, contact forces.

The scene holds the true poses of the five pegs and the bar (in the robot
base frame), plays the 3D camera + matching (noisy part poses in the camera
frame, per scan, seeded), attaches a peg to the gripper when the gripper closes
on it within the grasp tolerance (the V-groove centres it, thesis 6.7),
detaches it on open, applies the contact rule of :mod:`peg_geometry` and
computes the contact wrench for the NetF/T simulator.

Robot state comes in as poses of the robot's ``peg_tip`` frame (where a
nominally grasped peg's tip is) and ``ft_frame`` (the F/T wrench frame), both
in the base frame; :class:`ToolKinematics` computes them from joint positions
with pinocchio (:class:`~etasl_ros_control.kinematics.pinocchio_fk.PinocchioFk`) and the package URDF, and
does the reachability (IK) check.

Units: m, rad, N, N*m; frames as in :mod:`peg_geometry`.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..exceptions import InputError
from ..kinematics.pinocchio_fk import PinocchioFk
from ..kr6 import KR6_JOINTS, KR6_URDF_FILE
from .peg_geometry import (ContactState, PegLayout, contact_rule, depth_error, insertion_depth,
                           insertion_passed, invert_transform, lateral_error, radial_clearance,
                           tilt_angle)

__all__ = ["ToolKinematics", "CameraModel", "CameraFault", "parse_camera_faults", "Peg", "Hole", "SceneSim",
           "gripper_closed", "rotation_from_vector", "DEFAULT_ROBOT_URDF", "ARM_JOINTS", "CAMERA_JUMP_M",
           "make_scene", "PHYSICS_WORLDS"]

DEFAULT_ROBOT_URDF = Path(KR6_URDF_FILE)
ARM_JOINTS = KR6_JOINTS
CAMERA_JUMP_M = 0.10      # [m] default displacement of a ``jump`` camera fault (camera x)
PHYSICS_WORLDS = ("mujoco", "rules")   # who judges contact: the engine or the contact rule


def rotation_from_vector(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector ``w`` [rad] (Rodrigues)."""
    th = float(np.linalg.norm(w))
    if th < 1e-12:
        return np.eye(3)
    k = np.asarray(w, float) / th
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * kx @ kx


# --------------------------------------------------------------------------- kinematics
class ToolKinematics:
    """Forward/inverse kinematics of the KR6 + tool chain from the URDF (pinocchio).

    Args:
        urdf_path: robot URDF (default ``urdf/kr6r900sixx.urdf``, root base_link).
    """

    def __init__(self, urdf_path: str | Path | None = None):
        self._fk = PinocchioFk(Path(urdf_path or DEFAULT_ROBOT_URDF).read_text())
        self._pin, self.model, self.data, self.q = self._fk.pin, self._fk.model, self._fk.data, self._fk.q
        self._idx = {name: self._fk.joint_index(name) for name in ARM_JOINTS}
        self.lower = np.array([self.model.lowerPositionLimit[self._idx[n]] for n in ARM_JOINTS])
        self.upper = np.array([self.model.upperPositionLimit[self._idx[n]] for n in ARM_JOINTS])

    def frame_id(self, frame: str) -> int:
        """Pinocchio id of a URDF link/frame; raises FrameNotFound."""
        return self._fk.frame_id(frame)

    def _set(self, q_arm: Sequence[float]) -> None:
        for name, v in zip(ARM_JOINTS, q_arm):
            self.q[self._idx[name]] = v

    def fk(self, q_arm: Sequence[float], frames: Sequence[str] = ("peg_tip",)) -> list[np.ndarray]:
        """Poses T_base_frame (4x4) of ``frames`` for arm joints ``q_arm`` [rad]."""
        self._set(q_arm)
        self._fk.forward()
        return [self._fk.frame_pose(self.frame_id(f)) for f in frames]

    def ik(self, T_base_target: np.ndarray, frame: str = "peg_tip",
           q0: Sequence[float] = (0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0),
           iters: int = 300, tol: float = 1e-6) -> tuple[np.ndarray, bool]:
        """Damped least-squares IK within joint limits.

        Returns:
            (q_arm [rad], converged): converged when the pose error is below
            ``tol`` (m / rad) with every joint inside its limits.
        """
        pin = self._pin
        fid = self.frame_id(frame)
        target = pin.SE3(T_base_target[:3, :3].copy(), T_base_target[:3, 3].copy())
        q = np.array(q0, float)
        cols = [self.model.joints[self.model.getJointId(n)].idx_v for n in ARM_JOINTS]
        for _ in range(iters):
            self._set(q)
            pin.forwardKinematics(self.model, self.data, self.q)
            cur = pin.updateFramePlacement(self.model, self.data, fid)
            err = pin.log6(cur.actInv(target)).vector
            if np.linalg.norm(err) < tol:
                return q, bool(np.all(q >= self.lower) and np.all(q <= self.upper))
            J = pin.computeFrameJacobian(self.model, self.data, self.q, fid, pin.LOCAL)[:, cols]
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err)
            q = np.clip(q + dq, self.lower, self.upper)
        return q, False


# --------------------------------------------------------------------------- camera
class CameraModel:
    """3D camera + matching: part poses in the camera frame with per-scan noise.

    Noise: per-axis Gaussian position noise (sigma_position [m]) and a
    rotation vector with per-axis Gaussian components (sigma_angle [rad]),
    applied in the part frame; one draw per part and scan; seeded.
    """

    def __init__(self, T_base_camera: np.ndarray, sigma_position: float, sigma_angle: float,
                 noise: bool, seed: int):
        self.T_camera_base = invert_transform(T_base_camera)
        self.sigma_position = float(sigma_position)
        self.sigma_angle = float(sigma_angle)
        self.noise = bool(noise)
        self._rng = np.random.default_rng(seed)

    def measure(self, T_base_part: np.ndarray) -> np.ndarray:
        """One noisy measurement T_camera_part of a part's true pose T_base_part."""
        T = self.T_camera_base @ T_base_part
        if not self.noise:
            return T
        noisy = T.copy()
        noisy[:3, 3] += self._rng.normal(0.0, self.sigma_position, 3)
        noisy[:3, :3] = T[:3, :3] @ rotation_from_vector(self._rng.normal(0.0, self.sigma_angle, 3))
        return noisy


@dataclasses.dataclass
class CameraFault:
    """A broken measurement of one part, applied to the following scans (fault injection).

    Attributes:
        kind: ``nan`` (every pose entry NaN) or ``jump`` (position displaced by ``jump_m``
            along the camera x axis).
        part: part name (``peg_i`` or ``bar``).
        scans: scans affected from now on (0: every scan).
        jump_m: displacement of a ``jump`` [m].
        applied: scans this fault has broken so far.
    """

    kind: str
    part: str
    scans: int = 0
    jump_m: float = CAMERA_JUMP_M
    applied: int = 0

    @property
    def active(self) -> bool:
        return self.scans <= 0 or self.applied < self.scans

    def apply(self, T_camera_part: np.ndarray) -> np.ndarray:
        """The broken measurement of ``T_camera_part`` (and count it)."""
        self.applied += 1
        T = T_camera_part.copy()
        if self.kind == "nan":
            T[:3, :] = math.nan
        else:
            T[0, 3] += self.jump_m
        return T

    def spec(self) -> str:
        return f"{self.kind}:{self.part}:{self.scans}"


def parse_camera_faults(spec: str, parts: Sequence[str] = ()) -> list[CameraFault]:
    """Camera faults from ``'kind:part[:scans]'``, comma separated ('' = none).

    ``kind`` is ``nan`` or ``jump``; ``scans`` how many following scans are broken
    (omitted or 0: all of them), e.g. ``'jump:peg_1:2,nan:bar'``.

    Raises:
        InputError: unknown kind or part (``parts``: the valid names; empty = any), bad count.
    """
    out = []
    for item in (x.strip() for x in str(spec or "").split(",")):
        if not item:
            continue
        f = item.split(":")
        if len(f) not in (2, 3) or f[0] not in ("nan", "jump"):
            raise InputError(f"camera fault '{item}': expected 'nan|jump:<part>[:<scans>]'")
        if parts and f[1] not in parts:
            raise InputError(f"camera fault '{item}': unknown part '{f[1]}'; valid: {', '.join(parts)}")
        try:
            n = int(f[2]) if len(f) == 3 and f[2] != "" else 0
        except ValueError:
            raise InputError(f"camera fault '{item}': scans must be an integer, got '{f[2]}'") from None
        if n < 0:
            raise InputError(f"camera fault '{item}': scans must be >= 0")
        out.append(CameraFault(f[0], f[1], n))
    return out


def gripper_closed(gACT: int, gPR: int, gOBJ: int, close_request_min: int, previous: bool) -> bool:
    """Gripper state from Robotiq2FGripper_robot_input fields.

    Closed: activated, closing requested (gPR >= close_request_min) and stopped
    (gOBJ 2 contact while closing, or 3 at the requested position). Open: an
    opening request (gPR below the threshold) or deactivated. While moving the
    previous state is kept.
    """
    if not gACT or gPR < close_request_min:
        return False
    if gOBJ in (2, 3):
        return True
    return previous


# --------------------------------------------------------------------------- parts
@dataclasses.dataclass
class Hole:
    """A hole of the bar: entry frame (z into the hole) and drawn diameter [m]."""

    name: str
    T_base: np.ndarray
    diameter: float


@dataclasses.dataclass
class Peg:
    """A peg: true pose of its peg frame (tip centre, z towards the tip) and state."""

    name: str
    diameter: float
    T_base: np.ndarray
    state: str = "in_rack"          # in_rack | grasped | inserted | jammed | dropped | missing
    hole: Optional[str] = None
    lateral_at_entry: float = math.nan
    depth: float = math.nan
    tilt: float = math.nan
    passed: bool = False
    jams: int = 0
    collisions: int = 0


class SceneSim:
    """The simulated world of the peg task.

    Args:
        layout: the cell layout (:func:`peg_geometry.load_layout`).
        seed: overrides ``layout.seed`` (diameters seed, seed+1 camera, seed+2 grasp).
        noise: overrides ``layout.camera.noise``.
        missing: pegs (1-based numbers) that are not in the rack (fault injection): state
            ``missing``, the camera does not see them and the gripper closes on nothing.
    """

    def __init__(self, layout: PegLayout, seed: Optional[int] = None, noise: Optional[bool] = None,
                 missing: Sequence[int] = ()):
        self.layout = layout
        self.seed = layout.seed if seed is None else int(seed)
        rng = np.random.default_rng(self.seed)
        n = layout.n_holes
        d_holes = layout.bands["hole"].draw(rng, n)
        d_pegs = layout.bands[layout.peg_set].draw(rng, n)
        self.holes = [Hole(f"hole_{i + 1}", T.copy(), float(d)) for i, (T, d) in enumerate(zip(layout.T_base_holes, d_holes))]
        self.pegs = [Peg(f"peg_{i + 1}", float(d_pegs[i]), layout.T_base_peg_in_slot(i)) for i in range(n)]
        for k in missing:
            if not 1 <= int(k) <= n:
                raise InputError(f"missing peg {k}: valid peg numbers are 1..{n}")
            self.pegs[int(k) - 1].state = "missing"
        self.camera_faults: list[CameraFault] = []
        cam = layout.camera
        self.camera = CameraModel(cam.T_base_camera, cam.sigma_position, cam.sigma_angle,
                                  cam.noise if noise is None else noise, self.seed + 1)
        self._grasp_rng = np.random.default_rng(self.seed + 2)
        self.attached: Optional[Peg] = None
        self._T_tip_peg = np.eye(4)      # attached peg frame in the robot's peg_tip frame
        self.gripper_is_closed = False
        self.contact = ContactState.FREE
        self._hole: Optional[Hole] = None
        self._prev_depth = -math.inf
        self._block_depth = 0.0          # depth at which a COLLIDED/JAMMED peg is stopped [m]
        self._motion_sign = 1.0
        self.wrench_ft = np.zeros(6)     # last (Fx, Fy, Fz, Tx, Ty, Tz) on the tool in ft_frame
        self.wrench_base = np.zeros(6)
        self.events: list[str] = []

    # ------------------------------------------------------------------ camera
    def part_names(self) -> list[str]:
        """Names of the parts the camera reports: pegs and the bar."""
        return [p.name for p in self.pegs] + ["bar"]

    def true_pose(self, name: str) -> np.ndarray:
        """True pose T_base_part of a part ('peg_i', 'bar' or 'hole_i')."""
        for p in self.pegs:
            if p.name == name:
                return p.T_base.copy()
        if name == "bar":
            return self.layout.T_base_bar.copy()
        for h in self.holes:
            if h.name == name:
                return h.T_base.copy()
        raise InputError(f"unknown part '{name}'; valid: {', '.join(self.part_names())}")

    def visible_parts(self) -> list[str]:
        """Parts the camera sees: every part but the missing pegs."""
        return [p.name for p in self.pegs if p.state != "missing"] + ["bar"]

    def set_camera_faults(self, faults: Sequence[CameraFault]) -> None:
        """Replace the camera faults (see :func:`parse_camera_faults`); [] clears them."""
        self.camera_faults = list(faults)

    def scan(self) -> dict[str, np.ndarray]:
        """One camera scan: noisy T_camera_part of every visible part, camera faults applied."""
        out = {n: self.camera.measure(self.true_pose(n)) for n in self.visible_parts()}
        for f in self.camera_faults:
            if f.part in out and f.active:
                out[f.part] = f.apply(out[f.part])
        return out

    # ------------------------------------------------------------------ grasp
    def _try_attach(self, T_base_tip: np.ndarray) -> Optional[Peg]:
        g = self.layout.grasp
        z_g = T_base_tip[:3, 2]
        best, best_lat = None, math.inf
        for peg in self.pegs:
            if peg.state in ("jammed", "missing"):
                continue
            d = peg.T_base[:3, 3] - T_base_tip[:3, 3]
            axial = float(np.dot(d, z_g))
            lateral = float(np.linalg.norm(d - axial * z_g))
            tilt = tilt_angle(peg.T_base[:3, 2], z_g)
            if lateral <= g.lateral_tolerance and abs(axial) <= g.axial_tolerance and tilt <= g.tilt_tolerance \
                    and lateral < best_lat:
                best, best_lat = peg, lateral
        if best is None:
            return None
        # V-groove centring: lateral offset and tilt reset to the gripper's residual;
        # the axial position along the fingers is kept.
        axial = float(np.dot(best.T_base[:3, 3] - T_base_tip[:3, 3], z_g))
        T = np.eye(4)
        T[:3, 3] = (*self._grasp_rng.normal(0.0, g.precision, 2), axial)
        w = self._grasp_rng.normal(0.0, g.tilt_precision, 2)
        T[:3, :3] = rotation_from_vector(np.array([w[0], w[1], 0.0]))
        self._T_tip_peg = T
        self.attached = best
        best.state, best.hole, best.passed = "grasped", None, False
        best.lateral_at_entry = best.depth = best.tilt = math.nan
        self.events.append(f"attach {best.name}")
        return best

    def _release(self) -> None:
        peg = self.attached
        if peg is None:
            return
        ins = self.layout.insertion
        if self.contact in (ContactState.SLIDING, ContactState.BOTTOMED) and self._hole is not None:
            peg.state = "inserted"
            c = radial_clearance(self._hole.diameter, peg.diameter)
            peg.passed = insertion_passed(self.contact, peg.lateral_at_entry, peg.depth, c, ins)
        elif self.contact == ContactState.JAMMED:
            peg.state = "jammed"
        elif self._in_slot(peg.T_base) is not None:
            peg.state = "in_rack"
        else:
            peg.state = "dropped"
        self.events.append(f"release {peg.name} {peg.state}")
        self.attached = None
        self.contact, self._hole = ContactState.FREE, None
        self._prev_depth = -math.inf

    def _in_slot(self, T_base_peg: np.ndarray) -> Optional[int]:
        for i, T_s in enumerate(self.layout.T_base_slots):
            d = T_base_peg[:3, 3] - T_s[:3, 3]
            ax = float(np.dot(d, T_s[:3, 2]))
            if np.linalg.norm(d - ax * T_s[:3, 2]) < self.layout.slot_diameter / 2 and -0.005 <= ax <= self.layout.slot_depth + 1e-3:
                return i
        return None

    # ------------------------------------------------------------------ contact
    def _candidate_hole(self, p_tip: np.ndarray, z_peg: np.ndarray, diameter: float) -> tuple[Optional[Hole], float]:
        best, best_lat = None, math.inf
        for h in self.holes:
            lat = lateral_error(p_tip, z_peg, h.T_base[:3, 3], h.T_base[:3, 2])
            if lat < 0.5 * (h.diameter + diameter) and lat < best_lat:
                best, best_lat = h, lat
        return best, best_lat

    def _in_bar(self, p_base: np.ndarray) -> bool:
        p = invert_transform(self.layout.T_base_bar) @ np.append(p_base, 1.0)
        L, W, H = self.layout.bar_size
        return 0.0 <= p[0] <= L and abs(p[1]) <= W / 2 and -H <= p[2] <= 0.0

    def _contact_step(self, T_grip_peg: np.ndarray) -> np.ndarray:
        """Update the contact state of the attached peg; returns the force [N] on the tool (base frame)."""
        peg, ins, ct = self.attached, self.layout.insertion, self.layout.contact
        p, z = T_grip_peg[:3, 3], T_grip_peg[:3, 2]
        if self._hole is None:
            hole, _ = self._candidate_hole(p, z, peg.diameter)
        else:
            hole = self._hole
        force = np.zeros(3)
        if hole is None:
            # Not over a hole: the bar's top face (or body) blocks the tip.
            if self._in_bar(p):
                if self.contact != ContactState.COLLIDED:
                    peg.collisions += 1
                    self.events.append(f"collided {peg.name} bar")
                self.contact = ContactState.COLLIDED
                n_up = self.layout.T_base_bar[:3, 2]
                pen = -float(np.dot(p - self.layout.T_base_bar[:3, 3], n_up))
                force = ct.stiffness * max(0.0, pen) * n_up
            else:
                self.contact = ContactState.FREE
            return force
        p_h, z_h = hole.T_base[:3, 3], hole.T_base[:3, 2]
        depth = insertion_depth(p, p_h, z_h)
        if depth != self._prev_depth and math.isfinite(self._prev_depth):
            self._motion_sign = 1.0 if depth > self._prev_depth else -1.0
        c = radial_clearance(hole.diameter, peg.diameter)
        tilt = tilt_angle(z, z_h)
        if depth <= 0.0:
            if self.contact in (ContactState.JAMMED, ContactState.COLLIDED):
                self.events.append(f"recovered {peg.name} {hole.name}")
            self.contact, self._hole = ContactState.FREE, None
        elif self.contact == ContactState.FREE:
            # The tip crosses the entry plane now: record the lateral error at entry.
            lat = lateral_error(p, z, p_h, z_h)
            peg.lateral_at_entry, peg.hole = lat, hole.name
            self._hole = hole
            self.contact = contact_rule(lat, tilt, depth, c, ins)
            if self.contact == ContactState.COLLIDED:
                peg.collisions += 1
                self._block_depth = 0.0
                self.events.append(f"collided {peg.name} {hole.name}")
        if self.contact in (ContactState.SLIDING, ContactState.BOTTOMED):
            st = contact_rule(peg.lateral_at_entry, tilt, depth, max(c, 0.0), ins)
            if st == ContactState.JAMMED:
                peg.jams += 1
                self._block_depth = depth
                self.events.append(f"jammed {peg.name} {hole.name}")
            self.contact = st if st != ContactState.COLLIDED else self.contact
        self._prev_depth = depth
        # Forces on the tool.
        if self.contact in (ContactState.COLLIDED, ContactState.JAMMED):
            force = -ct.stiffness * max(0.0, depth - self._block_depth) * z_h
        elif self.contact in (ContactState.SLIDING, ContactState.BOTTOMED):
            e = (p - p_h) - depth * z_h
            e_n = float(np.linalg.norm(e))
            f_lat = ct.lateral_stiffness * max(0.0, e_n - max(c, 0.0))
            if f_lat > 0.0:
                force -= f_lat * e / e_n
            fit = ct.fit_friction * max(0.0, 1.0 - max(c, 0.0) / ct.fit_reference_clearance)
            force -= self._motion_sign * (ct.friction * f_lat + fit) * z_h
            if depth > ins.hole_depth:
                force -= ct.stiffness * (depth - ins.hole_depth) * z_h
        return force

    def _peg_pose_constrained(self, T_grip_peg: np.ndarray) -> np.ndarray:
        """Where the attached peg really is: the hole walls and blocks constrain it."""
        if self._hole is None or self.contact == ContactState.FREE:
            return T_grip_peg
        p_h, z_h = self._hole.T_base[:3, 3], self._hole.T_base[:3, 2]
        T = T_grip_peg.copy()
        depth = insertion_depth(T[:3, 3], p_h, z_h)
        if self.contact in (ContactState.SLIDING, ContactState.BOTTOMED):
            # Chamfer + flex line the peg tip up with the hole axis (orientation: gripper's).
            T[:3, 3] = p_h + min(depth, self.layout.insertion.hole_depth) * z_h
        else:
            T[:3, 3] = T[:3, 3] - (depth - self._block_depth) * z_h
        return T

    # ------------------------------------------------------------------ cycle
    def update(self, T_base_tip: np.ndarray, T_base_ft: np.ndarray, closed: bool) -> np.ndarray:
        """Advance the scene with the robot's tool poses and the gripper state.

        Args:
            T_base_tip: pose of the robot's ``peg_tip`` frame in the base frame.
            T_base_ft: pose of ``ft_frame`` in the base frame.
            closed: gripper closed (see :func:`gripper_closed`).

        Returns:
            Wrench (Fx, Fy, Fz [N], Tx, Ty, Tz [N*m]) exerted on the tool by the
            scene, in ``ft_frame`` about its origin (what the sensor measures
            before bias). Also kept in ``wrench_ft`` / ``wrench_base``.
        """
        if closed and not self.gripper_is_closed and self.attached is None:
            self._try_attach(T_base_tip)
        elif not closed and self.gripper_is_closed:
            self._release()
        self.gripper_is_closed = closed
        self.wrench_ft[:] = 0.0
        self.wrench_base[:] = 0.0
        if self.attached is None:
            return self.wrench_ft
        T_grip_peg = T_base_tip @ self._T_tip_peg
        force = self._contact_step(T_grip_peg)
        peg = self.attached
        peg.T_base = self._peg_pose_constrained(T_grip_peg)
        if self._hole is not None:
            peg.depth = insertion_depth(peg.T_base[:3, 3], self._hole.T_base[:3, 3], self._hole.T_base[:3, 2])
            peg.tilt = tilt_angle(T_grip_peg[:3, 2], self._hole.T_base[:3, 2])
        torque = np.cross(T_grip_peg[:3, 3] - T_base_ft[:3, 3], force)
        self.wrench_base[:3], self.wrench_base[3:] = force, torque
        R = T_base_ft[:3, :3]
        self.wrench_ft[:3], self.wrench_ft[3:] = R.T @ force, R.T @ torque
        return self.wrench_ft

    def state(self) -> dict:
        """JSON-able state: per peg insertion state and measures, gripper, contact."""
        ins = self.layout.insertion
        pegs = {}
        for p in self.pegs:
            hole = next((h for h in self.holes if h.name == p.hole), None)
            c = radial_clearance(hole.diameter, p.diameter) if hole else None
            pegs[p.name] = {
                "state": p.state, "hole": p.hole, "diameter_m": p.diameter,
                "hole_diameter_m": hole.diameter if hole else None, "clearance_m": c,
                "lateral_error_at_entry_m": _num(p.lateral_at_entry), "depth_m": _num(p.depth),
                "depth_error_m": _num(depth_error(p.depth, ins.depth_target)) if math.isfinite(p.depth) else None,
                "tilt_rad": _num(p.tilt), "passed": bool(p.passed), "jams": p.jams, "collisions": p.collisions,
                "position_m": [float(v) for v in p.T_base[:3, 3]],
            }
        return {"world": "rules", "attached": self.attached.name if self.attached else None,
                "gripper_closed": self.gripper_is_closed, "contact": self.contact.value,
                "active_hole": self._hole.name if self._hole else None,
                "peg_set": self.layout.peg_set, "pegs": pegs,
                "camera_faults": [{"fault": f.spec(), "applied": f.applied} for f in self.camera_faults]}


def make_scene(physics: str, layout: PegLayout, seed: Optional[int] = None, noise: Optional[bool] = None,
               missing: Sequence[int] = (), period_s: float = 0.004) -> "SceneSim":
    """The scene of world ``physics``: ``rules`` (:class:`SceneSim`) or ``mujoco``
    (:class:`~etasl_ros_control.devices.mujoco_scene.MujocoScene`, one update = ``period_s`` [s] of engine time).

    Raises:
        InputError: an unknown world (names the valid ones).
    """
    if physics == "rules":
        return SceneSim(layout, seed=seed, noise=noise, missing=missing)
    if physics == "mujoco":
        from .mujoco_scene import MujocoScene

        return MujocoScene(layout, seed=seed, noise=noise, missing=missing, period_s=period_s)
    raise InputError(f"physics '{physics}' unknown; valid: {', '.join(PHYSICS_WORLDS)}")


def _num(v: float) -> Optional[float]:
    return float(v) if math.isfinite(v) else None
