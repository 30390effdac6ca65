"""The SMACH machine of a generated task on the ROS stack (``cad_to_task sequence``).

Per step of the task file's ``SEQUENCE``: activate ``+<group> -<previous>``
on ``/<controller>/activate_cmd`` and wait for the step's e_event (the
listener subscribes before the activation, so a same-cycle event is not
missed); then the gripper action ("close": expect an object; "open"). Before
each part's ``_pick_approach`` the camera is scanned (averaged poses for the
pose republisher). A ``<part>.force_cap`` event aborts. Any abort switches
every group off.

:ROS Parameters:
    ``~task_file`` (str, required): the generated task (its ``SEQUENCE``).
    ``~controller`` (str, ``etasl_controller_cmd``).
    ``~scan_service`` (str, ``/scene_simulator/scan``), ``~n_scans`` (int, 8),
    ``~camera_prefix`` (``/camera/parts``), ``~averaged_prefix`` (``/camera/averaged``),
    ``~parts`` (list of camera part names, default peg_1..peg_5, bar; ``auto``: the task's
    components, ``BASE`` and ``PARTS``, by their CAD names).
    ``~stage_timeout`` (float, s, 20), ``~gripper_timeout`` (float, s, 5), ``~start_delay`` (float, s, 0.5),
    ``~settle`` (float, s, 0.3): dwell at the grasp pose before closing,
    ``~exit_on_done`` (bool, false), ``~result_file`` (str, '': also write the result JSON there),
    ``~scene_state_topic`` (str, ``/scene_simulator/state``: its latest JSON goes into the result; '' = none).

:Topics: out ``~state`` (String, active state, latched), ``~result`` (String JSON:
    outcome, reason, makespan_s, steps, latched).
"""
from __future__ import annotations

from typing import Callable, Sequence


__all__ = ["build_cad_machine"]


def build_cad_machine(steps: Sequence[tuple], controller: str, listener, stop, scan_factory: Callable,
                      grip_factory: Callable, stage_timeout: float, on_step: Callable[[str], None] = lambda s: None,
                      settle_s: float = 0.3):
    """SMACH machine (outcomes succeeded/aborted/preempted) for ``steps`` of a generated task.

    ``scan_factory(part)`` makes the camera state run before ``part``'s first step;
    ``grip_factory(position, expect_object)`` the gripper states; before closing, the arm
    settles for ``settle_s`` [s] (ROS time) so the object sensing sees the final pose.
    """
    import smach

    from ...sequence.machine import add_stop_state, sequence_machine
    from ...sequence.states import ActivateCmd, Callback
    svc = f"/{controller}/activate_cmd"
    sm = sequence_machine()
    ab = {"aborted": "STOP", "preempted": "preempted"}
    names = [s[0].upper() for s in steps]
    scans = [k == 0 or s[0].endswith("_pick_approach") for k, s in enumerate(steps)]

    def entry(k: int) -> str:
        if k >= len(steps):
            return "succeeded"
        return f"SCAN_{names[k]}" if scans[k] else names[k]
    with sm:
        prev = None
        for k, (group, event, grip) in enumerate(steps):
            name = names[k]
            part = group[:group.rindex("_pick_approach")] if group.endswith("_pick_approach") \
                else group.rsplit("_", 1)[0]
            if scans[k]:
                smach.StateMachine.add(f"SCAN_{name}", scan_factory(part), transitions={"succeeded": name, **ab})
            cmd = f"+{group}" + (f" -{prev}" if prev else "")
            evs = {event: "succeeded", f"{part}.force_cap": "capped"}
            smach.StateMachine.add(name, ActivateCmd(listener, svc, cmd, evs, stage_timeout, stop),
                                   transitions={"succeeded": f"DONE_{name}", "capped": f"CAPPED_{name}", **ab})

            def done(ud, name=name):
                on_step(name)
                return "succeeded"
            first_grip = (f"SETTLE_{name}" if grip == "close" and settle_s > 0 else f"GRIP_{name}") if grip else None
            smach.StateMachine.add(f"DONE_{name}", Callback(done, stop=stop),
                                   transitions={"succeeded": first_grip or entry(k + 1), **ab})

            def capped(ud, part=part):
                ud.reason = f"force cap exceeded on {part}"
                return "aborted"
            smach.StateMachine.add(f"CAPPED_{name}", Callback(capped, stop=stop),
                                   transitions={"succeeded": "STOP", **ab})
            if grip:
                target = f"GRIP_{name}"
                if grip == "close" and settle_s > 0:
                    def settle(ud):
                        import rospy
                        rospy.sleep(settle_s)
                        return "succeeded"
                    smach.StateMachine.add(f"SETTLE_{name}", Callback(settle, stop=stop),
                                           transitions={"succeeded": target, **ab})
                    target = f"SETTLE_{name}"
                smach.StateMachine.add(f"GRIP_{name}", grip_factory(255 if grip == "close" else 0, grip == "close"),
                                       transitions={"succeeded": entry(k + 1), **ab})
            prev = group

        def do_stop(ud):
            _all_off(svc, [s[0] for s in steps])
            return "aborted"
        add_stop_state(Callback(do_stop))
    return sm


def make_scan_and_wait():
    """A ScanRequest class that also waits until the given controller pose inputs carry the new scan.

    The pose republisher forwards the averaged poses to ``/<controller>/<name>_frame``; activating
    a motion before they arrive would move to the old (or default) poses.
    """
    import threading as _th

    import rospy
    from geometry_msgs.msg import Pose

    from ...sequence.states import ScanRequest

    class ScanAndWait(ScanRequest):
        def __init__(self, controller: str, inputs: Sequence[str], wait_s: float = 5.0, **kw):
            super().__init__(**kw)
            self._fresh: dict[str, bool] = {n: False for n in inputs}
            self._cv = _th.Condition()
            self._wait_s = wait_s
            self._in_subs = [rospy.Subscriber(f"/{controller}/{n}", Pose, self._in_cb, callback_args=n,
                                              queue_size=5) for n in inputs]

        def _in_cb(self, msg, name: str) -> None:
            with self._cv:
                self._fresh[name] = True
                self._cv.notify_all()

        def execute(self, ud) -> str:
            with self._cv:
                for n in self._fresh:
                    self._fresh[n] = False
            out = super().execute(ud)
            if out != "succeeded":
                return out
            import time as _t
            end = _t.monotonic() + self._wait_s
            with self._cv:
                while not all(self._fresh.values()):
                    if _t.monotonic() >= end:
                        missing = [n for n, f in self._fresh.items() if not f]
                        return self._abort(ud, f"scan: the controller got no new pose for {', '.join(missing)}")
                    self._cv.wait(0.01)
            return "succeeded"
    return ScanAndWait


def _all_off(service: str, groups: Sequence[str]) -> None:
    import rospy

    from ...srv import Command
    try:
        rospy.wait_for_service(service, timeout=1.0)
        rospy.ServiceProxy(service, Command)(" ".join(f"-{g}" for g in groups))
    except (rospy.ROSException, rospy.ServiceException):
        pass
