"""The peg-in-hole SMACH machine (thesis 6.8), built on :mod:`.states`.

First ``WAIT_HARDWARE``: the robot connected (first valid RSI datagram) and the
controller running, within ``hardware_timeout_s`` (wall time); else the run aborts
with a reason naming it (``robot not connected: no RSI datagram on ... for 30 s``)
before anything moves. Then per peg i::

    (MOVE_1: +pickup_lineup_1, the first line-up starts while SCAN_1 / OPEN_1 run)
    SCAN_i -> OPEN_i -> PICKUP_LINEUP_i -> CLOSEIN_i (fingers around the peg) -> CLOSE_i (gOBJ 2)
      -> GRASPED_i (grasp pose) [-> JUDGE_GRASP_i] -> LIFT_i -> BIAS_i -> INSERTION_LINEUP_i -> INSERT_i
           INSERT_i --capped--> RETRY_i -> RESCAN_i -> INSERTION_LINEUP_i   (once; twice -> aborted)
      -> RELEASE_i (request echoed, fingers opening) [-> JUDGE_INSERT_i] -> RETRACT_i -> PLACED_i
      -> START_{i+1} ... -> WAIT_HOME (or GO_HOME) -> succeeded

With a judge (``scene_state_topic``: the scene simulator's per-peg state) the bracketed states
make the world confirm each grasp and insertion (:class:`.states.SceneCheck`): a peg the scene
does not show in the gripper, or not inserted within tolerance, aborts with the scene's verdict;
a scene that stopped (error status, silent) aborts at once (the node's health watch).

The task's monitors chain the motion groups themselves (see the table in
``config/tasks/peg_in_hole.py``): the machine activates only where a gripper
action sits between two motions (``+pickup_lineup_1``, ``-hold +lift_i``,
``-hold +retract_i``) and otherwise waits for the monitor's e_event payload.
Any abort goes through STOP (every motion group off, ``hold`` on, the
control node's ``stop`` service if configured), which publishes the reason.

Scans: SCAN_i / RESCAN_i need only ``peg_i`` and the bar (a peg missing from
the rack stops the run at its own scan, not before); the other parts are
published when seen. Rejected camera poses (non-finite, outliers) are counted
in :attr:`PegProgress.input_faults`. ``scan_source`` picks the state
(:mod:`.scan_sources`): ``service`` (a scan service per scan), ``camera`` (a
window of the camera pipeline's stream) or ``fixed`` (the layout's part poses).
"""
from __future__ import annotations

import dataclasses
import json
import threading
import time as _wall
from typing import Any, Callable, Optional

import smach

from ..exceptions import ConfigError
from .health import SceneJudge, peg_verdict
from .machine import add_stop_state, sequence_machine
from .overlap import GripperSend, PrimedWaitForHardware as WaitForHardware, SharedActivateCmd as ActivateCmd
from .states import Callback, EventListener, GripperCommand, SceneCheck, ScanRequest, StopFlag, TriggerCall, WaitForEvent

STOP_CMD = "-pickup* -lift* -insert* -retract* -home +global.hold"


@dataclasses.dataclass
class PegSequenceConfig:
    """Names and limits of the sequence (all ROS names absolute or relative to the node).

    Attributes:
        controller: eTaSL controller name (``/<controller>/activate_cmd``, ``e_event``).
        n_pegs: pegs to insert.
        scan_source: ``service``, ``camera`` or ``fixed`` (:mod:`.scan_sources`).
        scan_service: camera scan (std_srvs/Trigger), e.g. ``/scene_simulator/scan`` (``service``).
        layout_file: cell layout with the fixed part poses (``fixed``; '' = config/peg_layout.yaml).
        n_scans: scans averaged per request.
        scan_timeout_s: wall time [s] the camera may take (connections, service, poses).
        camera_prefix, averaged_prefix: PoseStamped topics read / averaged ones written.
        bias_service: NetF/T bias (std_srvs/Trigger); '' = none.
        stop_service: control node brake (std_srvs/Trigger) on abort; '' = none.
        stage_timeout_s: ROS time a motion stage may take [s].
        gripper_timeout_s: ROS time a gripper command may take [s].
        max_retries: insertion retries after a force cap.
        gripper_speed, gripper_force: rSP, rFR.
        hardware_state_topic: the control node's ``~hardware_state`` ('' = do not wait).
        hardware_timeout_s: wall time [s] the robot may take to connect and the controller to run.
        list_controllers_service: the controller manager's list_controllers.
        scene_state_topic: the world's judge (scene simulator ``~state``); '' = no judge (a real cell).
        scene_max_age_s: [s] wall and ROS time without a scene state: the scene stopped, the run aborts.
        judge_timeout_s: [s] wall the scene may take to show a grasp or an insertion.
    """

    controller: str = "etasl_controller_cmd"
    n_pegs: int = 5
    scan_source: str = "service"
    scan_service: str = "/scene_simulator/scan"
    layout_file: str = ""
    n_scans: int = 8
    scan_timeout_s: float = 3.0
    camera_prefix: str = "/camera/parts"
    averaged_prefix: str = "/camera/averaged"
    bias_service: str = ""
    stop_service: str = ""
    stage_timeout_s: float = 20.0
    gripper_timeout_s: float = 5.0
    max_retries: int = 1
    gripper_speed: int = 255
    gripper_force: int = 100
    hardware_state_topic: str = "/etasl_control_node/hardware_state"
    hardware_timeout_s: float = 30.0
    list_controllers_service: str = "/controller_manager/list_controllers"
    scene_state_topic: str = ""
    scene_max_age_s: float = 3.0
    judge_timeout_s: float = 3.0


class PegProgress:
    """Per-peg bookkeeping of a run (times in ROS time [s]); published as JSON."""

    def __init__(self, n: int, publish: Callable[[str], None] = lambda s: None):
        self.pegs = [{"peg": i, "retries": 0, "t_start": None, "t_end": None, "state": "pending"}
                     for i in range(1, n + 1)]
        self.publish = publish
        self.lock = threading.Lock()
        self.input_faults: list[dict[str, Any]] = []

    def add_input_fault(self, fault: dict[str, Any]) -> None:
        """Record a rejected input (e.g. a scan's non-finite or outlier poses)."""
        with self.lock:
            self.input_faults.append(dict(fault))

    def faults(self) -> list[dict[str, Any]]:
        with self.lock:
            return [dict(f) for f in self.input_faults]

    def start(self, i: int, t: float) -> None:
        with self.lock:
            p = self.pegs[i - 1]
            if p["t_start"] is None:
                p["t_start"] = t
                p["state"] = "running"

    def done(self, i: int, t: float, scene: Optional[dict] = None) -> None:
        """Peg i placed at ROS time ``t``; ``scene``: the judge's entry for it (None: no judge)."""
        with self.lock:
            p = self.pegs[i - 1]
            p["t_end"], p["state"] = t, "placed"
            p["time_s"] = t - (p["t_start"] if p["t_start"] is not None else t)
            p["scene_state"] = None if scene is None else scene.get("state")
            p["judged"] = scene is not None
        self.publish(json.dumps({"progress": p}))

    def as_list(self) -> list[dict[str, Any]]:
        with self.lock:
            return [dict(p) for p in self.pegs]


def build_peg_machine(cfg: PegSequenceConfig, listener: EventListener, stop: StopFlag,
                      progress: PegProgress, now: Callable[[], float],
                      judge: Optional[SceneJudge] = None) -> smach.StateMachine:
    """The machine (outcomes succeeded/aborted/preempted; userdata ``reason``).

    With a ``judge`` (the scene simulator's state) every grasp and every insertion is
    confirmed by the world (``JUDGE_GRASP_i``, ``JUDGE_INSERT_i``) before the run goes on.
    """
    svc = f"/{cfg.controller}/activate_cmd"
    parts = [f"peg_{i}" for i in range(1, 6)] + ["bar"]
    sm = sequence_machine()
    scan = _scan_factory(cfg, parts, stop, progress, listener)
    with sm:
        if cfg.hardware_state_topic:
            smach.StateMachine.add("WAIT_HARDWARE",
                                   WaitForHardware(cfg.hardware_state_topic, [cfg.controller], cfg.hardware_timeout_s,
                                                   cfg.list_controllers_service, stop=stop),
                                   transitions={"succeeded": "START_1", "aborted": "aborted", "preempted": "preempted"})
        for i in range(1, cfg.n_pegs + 1):
            _add_peg_states(cfg, i, svc, listener, stop, progress, now, judge, scan)
        _add_end_states(cfg, svc, listener, stop)
    return sm


def _judge_states(cfg: PegSequenceConfig, judge: SceneJudge, stop: StopFlag, now: Callable[[], float]):
    """(grasp check, insertion check) factories of peg i: the scene confirms the step."""
    def problem() -> str:
        return judge.problem(_wall.monotonic(), now())

    def grasp(i: int) -> SceneCheck:
        def verdict():
            held = judge.attached()
            return held == f"peg_{i}", f"scene: peg_{i} not in the gripper after closing (attached: {held})"
        return SceneCheck(verdict, problem, cfg.judge_timeout_s, stop, judge.wait)

    def insert(i: int) -> SceneCheck:
        return SceneCheck(lambda: peg_verdict(judge.peg(i), i), problem, cfg.judge_timeout_s, stop, judge.wait)
    return grasp, insert


def _add_peg_states(cfg: PegSequenceConfig, i: int, svc: str, listener: EventListener, stop: StopFlag,
                    progress: PegProgress, now: Callable[[], float], judge: Optional[SceneJudge],
                    scan: Callable[[int, str], smach.State]) -> None:
    """Peg i's states, START_i .. PLACED_i (inside the machine's ``with`` block)."""
    T = cfg.stage_timeout_s
    ab = {"aborted": "STOP", "preempted": "preempted"}
    add = smach.StateMachine.add
    nxt = f"START_{i + 1}" if i < cfg.n_pegs else "WAIT_HOME"
    chained_next = i < 5     # the task's retract_i monitor starts pickup_lineup_{i+1} (i < 5)

    def grip(pos: int, obj: bool):
        return GripperCommand(pos, expect_object=obj, speed=cfg.gripper_speed, force=cfg.gripper_force,
                              timeout_s=cfg.gripper_timeout_s, stop=stop)

    def mark_start(ud):
        progress.start(i, now())
        return "succeeded"
    add(f"START_{i}", Callback(mark_start, stop=stop), transitions={"succeeded": "MOVE_1" if i == 1 else f"SCAN_{i}",
                                                                    **ab})
    if i == 1:     # overlap: the first line-up starts towards the layout's slot while scanning and opening
        add("MOVE_1", ActivateCmd(listener, svc, "+global.pickup_lineup_1", None, T, stop),
            transitions={"succeeded": "SCAN_1", **ab})
    add(f"SCAN_{i}", scan(i, f"SCAN_{i}"), transitions={"succeeded": f"OPEN_{i}", **ab})
    add(f"OPEN_{i}", grip(0, False), transitions={"succeeded": f"PICKUP_LINEUP_{i}", **ab})
    add(f"PICKUP_LINEUP_{i}", WaitForEvent(listener, f"-global.pickup_lineup_{i} +global.pickup_closein_{i}", T, stop),
        transitions={"succeeded": f"CLOSEIN_{i}", **ab})
    # overlap (sequence/overlap.py): close once the peg is between the fingers, lift on gOBJ 2 + grasp pose
    add(f"CLOSEIN_{i}", WaitForEvent(listener, f"fingers_around_{i}", T, stop),
        transitions={"succeeded": f"CLOSE_{i}", **ab})
    judged_grasp, judged_insert = _judge_states(cfg, judge, stop, now) if judge is not None else (None, None)
    after_grasp, after_release = (f"JUDGE_GRASP_{i}", f"JUDGE_INSERT_{i}") if judge is not None else \
        (f"LIFT_{i}", f"RETRACT_{i}")
    add(f"CLOSE_{i}", grip(255, True), transitions={"succeeded": f"GRASPED_{i}", **ab})
    add(f"GRASPED_{i}", WaitForEvent(listener, f"-global.pickup_closein_{i} +global.hold", T, stop),
        transitions={"succeeded": after_grasp, **ab})
    if judge is not None:
        add(f"JUDGE_GRASP_{i}", judged_grasp(i), transitions={"succeeded": f"LIFT_{i}", **ab})
    add(f"LIFT_{i}", ActivateCmd(listener, svc, f"-global.hold +global.lift_{i}",
                                 f"-global.lift_{i} +global.insertion_lineup_{i}", T, stop),
        transitions={"succeeded": f"BIAS_{i}", **ab})
    bias = TriggerCall(cfg.bias_service, optional=True, stop=stop) if cfg.bias_service else \
        Callback(lambda ud: "succeeded", stop=stop)
    add(f"BIAS_{i}", bias, transitions={"succeeded": f"INSERTION_LINEUP_{i}", **ab})
    add(f"INSERTION_LINEUP_{i}", WaitForEvent(listener, f"-global.insertion_lineup_{i} +global.insert_{i}", T, stop),
        transitions={"succeeded": f"INSERT_{i}", **ab})
    add(f"INSERT_{i}", WaitForEvent(listener, {f"-global.insert_{i} +global.hold": "succeeded",
                                               f"-global.insert_{i} +global.insertion_lineup_{i}": "capped"}, T, stop),
        transitions={"succeeded": f"RELEASE_{i}", "capped": f"RETRY_{i}", **ab})

    def retry(ud):
        with progress.lock:
            p = progress.pegs[i - 1]
            p["retries"] += 1
            n = p["retries"]
        if n > cfg.max_retries:
            ud.reason = f"force cap exceeded {n} times on peg {i}"
            return "aborted"
        return "succeeded"
    add(f"RETRY_{i}", Callback(retry, stop=stop), transitions={"succeeded": f"RESCAN_{i}", **ab})
    add(f"RESCAN_{i}", scan(i, f"RESCAN_{i}"), transitions={"succeeded": f"INSERTION_LINEUP_{i}", **ab})
    add(f"RELEASE_{i}", GripperSend(0, speed=cfg.gripper_speed, force=cfg.gripper_force, timeout_s=cfg.gripper_timeout_s,
                                    stop=stop), transitions={"succeeded": after_release, **ab})
    if judge is not None:
        add(f"JUDGE_INSERT_{i}", judged_insert(i), transitions={"succeeded": f"RETRACT_{i}", **ab})
    after = f"-global.retract_{i} +global.pickup_lineup_{i + 1}" if chained_next else \
        f"-global.retract_{i} +global.home"
    add(f"RETRACT_{i}", ActivateCmd(listener, svc, f"-global.hold +global.retract_{i}", after, T, stop),
        transitions={"succeeded": f"PLACED_{i}", **ab})

    def placed(ud, last=(i == cfg.n_pegs)):
        progress.done(i, now(), judge.peg(i) if judge is not None else None)
        return "home" if (last and chained_next) else "succeeded"
    add(f"PLACED_{i}", Callback(placed, extra_outcomes=["home"], stop=stop),
        transitions={"succeeded": nxt, "home": "GO_HOME", **ab})


def _add_end_states(cfg: PegSequenceConfig, svc: str, listener: EventListener, stop: StopFlag) -> None:
    """GO_HOME / WAIT_HOME and STOP (inside the machine's ``with`` block)."""
    T = cfg.stage_timeout_s
    ab = {"aborted": "STOP", "preempted": "preempted"}
    smach.StateMachine.add("GO_HOME", ActivateCmd(listener, svc, f"-global.pickup_lineup_{cfg.n_pegs + 1} +global.home",
                                                  "-global.home +global.hold", T, stop),
                           transitions={"succeeded": "succeeded", **ab})
    smach.StateMachine.add("WAIT_HOME", WaitForEvent(listener, "-global.home +global.hold", T, stop),
                           transitions={"succeeded": "succeeded", **ab})

    def do_stop(ud):
        _stop_robot(svc, cfg.stop_service)
        return "aborted"
    add_stop_state(Callback(do_stop))


def _scan_factory(cfg: PegSequenceConfig, parts: list[str], stop: StopFlag, progress: PegProgress,
                  listener: EventListener) -> Callable[[int, str], smach.State]:
    """``scan(i, label)``: the SCAN_i / RESCAN_i state of ``cfg.scan_source``."""
    from .scan_sources import SCAN_SOURCES, CameraStream, FixedPoses, layout_part_poses
    if cfg.scan_source not in SCAN_SOURCES:
        raise ConfigError("scan_source", cfg.scan_source, "one of " + ", ".join(SCAN_SOURCES))
    common = dict(stop=stop, on_faults=progress.add_input_fault, controller_error=lambda: listener.error,
                  timeout_s=cfg.scan_timeout_s)
    if cfg.scan_source == "fixed":
        poses, frame = layout_part_poses(cfg.layout_file)
        return lambda i, label: FixedPoses(poses, frame, cfg.averaged_prefix, required=[f"peg_{i}", "bar"], stop=stop)
    if cfg.scan_source == "camera":
        return lambda i, label: CameraStream(parts, cfg.n_scans, cfg.camera_prefix, cfg.averaged_prefix,
                                             required=[f"peg_{i}", "bar"], label=label, **common)
    return lambda i, label: ScanRequest(cfg.scan_service, parts, cfg.n_scans, cfg.camera_prefix,
                                        cfg.averaged_prefix, required=[f"peg_{i}", "bar"], label=label, **common)


def _stop_robot(activate_service: str, stop_service: str) -> None:
    """Every motion group off and hold on; then the control node's brake (best effort)."""
    import rospy
    from std_srvs.srv import Trigger
    from ..srv import Command
    try:
        rospy.wait_for_service(activate_service, timeout=1.0)
        rospy.ServiceProxy(activate_service, Command)(STOP_CMD)
    except (rospy.ROSException, rospy.ServiceException):
        pass
    if stop_service:
        try:
            rospy.wait_for_service(stop_service, timeout=1.0)
            rospy.ServiceProxy(stop_service, Trigger)()
        except (rospy.ROSException, rospy.ServiceException):
            pass
