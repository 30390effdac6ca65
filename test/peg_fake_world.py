"""Fake controller, gripper and camera for test_peg_sequence (a child rospy node).

Usage: peg_fake_world.py '<json options>'. Prints READY, then one JSON line with
the sequence's result and every activate_cmd it received, and exits.

Options: capped {peg: n} force-cap events per peg; silent (group whose
monitor never fires); gripper_fault (gFLT 0x07 on close); no_object (gOBJ 3
on close); stop_at (group: on its activation the fake calls /peg_sequence/stop);
error_at (group: the controller publishes "error: ..." on e_event instead);
error_on_release (the error comes while the machine waits for the gripper to open);
same_cycle (publish a group's event before the activate_cmd reply);
camera_stream_hz (the camera streams poses by itself at this rate, as a real pipeline);
no_scan_service (no /scene_simulator/scan); robot_after (s: the control node's ~hardware_state
says "waiting for robot: ..." that long, then "running"; null: never; default 0: running at once);
controller_after (s: the controller's activate_cmd comes that late) with compiling (meanwhile the
control node says "compiling task ..." on rosout) or compiling_param (it only sets its ~compiling
parameter, once, before the sequence starts: no rosout line to catch); reregister_after (n: after the
n-th activate_cmd the controller's service goes away and comes back 0.5 s later, as on a controller
reload: a kept connection to it is dead).
The output also lists scan_calls and the averaged poses the machine published (``averaged``:
part -> [frame, x, y, z]).
"""
import json
import sys
import threading
import time

import rospy
from rospy.impl import tcpros_service
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String
from std_srvs.srv import Trigger, TriggerResponse

from etasl_ros_control.msg import Robotiq2FGripper_robot_input, Robotiq2FGripper_robot_output
from etasl_ros_control.srv import Command, CommandResponse

opt = json.loads(sys.argv[1])
rospy.init_node("fake_world", disable_signals=True)
C = "/etasl_controller_cmd"
ev_pub = rospy.Publisher(C + "/e_event", String, queue_size=100)
commands, lock = [], threading.Lock()
services: dict = {}     # name -> the rospy.Service serving it (reregister replaces it)
capped = {int(k): v for k, v in opt.get("capped", {}).items()}


def done_payload(g):
    name, _, idx = g.rpartition("_")
    if g == "home":
        return "-global.home +global.hold"
    if g == "hold" or not idx.isdigit():
        return None
    i = int(idx)
    return {"pickup_lineup": f"-global.pickup_lineup_{i} +global.pickup_closein_{i}",
            "pickup_closein": f"-global.pickup_closein_{i} +global.hold",
            "lift": f"-global.lift_{i} +global.insertion_lineup_{i}",
            "insertion_lineup": f"-global.insertion_lineup_{i} +global.insert_{i}",
            "insert": (f"-global.insert_{i} +global.insertion_lineup_{i}" if capped.get(i, 0) > 0
                       else f"-global.insert_{i} +global.hold"),
            "retract": f"-global.retract_{i} +global.pickup_lineup_{i + 1}" if i < 5 else "-global.retract_5 +global.home",
            }.get(name)


def started(g):
    """Group g was activated: its monitor fires later (or never)."""
    if g == opt.get("stop_at"):
        threading.Thread(target=lambda: rospy.ServiceProxy("/peg_sequence/stop", Trigger)(), daemon=True).start()
        return
    if g == opt.get("silent"):
        return
    if g == opt.get("error_at"):      # the controller aborts (e.g. a silent NetF/T: input stale)
        threading.Timer(0.02, lambda: ev_pub.publish(String("error: input 'netft_data' is stale (0.50 s)"))).start()
        return
    p = done_payload(g)
    if p is None:
        return
    if g.startswith("insert_") and capped.get(int(g[7:]), 0) > 0:
        capped[int(g[7:])] -= 1

    def fire():
        if g.startswith("pickup_closein_"):      # the task's fingers_around_i monitor fires first (no switch)
            ev_pub.publish(String("fingers_around_" + g.rsplit("_", 1)[1]))
        ev_pub.publish(String(p))
        for tok in p.split():
            if tok.startswith("+"):
                started(tok[8:])
    if opt.get("same_cycle"):
        fire()
    else:
        threading.Timer(0.02, fire).start()


def on_cmd(req):
    with lock:
        commands.append(req.command)
        if len(commands) == opt.get("reregister_after"):
            threading.Thread(target=reregister, daemon=True).start()
    for tok in req.command.split():
        if tok.startswith("+"):
            started(tok[1:].replace("global.", ""))
    return CommandResponse(ok=True)


def _recording_handle(self, transport, header):
    """rospy's service connection handler, with the connection kept (reregister closes it)."""
    connections.append(transport)
    return _handle(self, transport, header)


_handle = tcpros_service.ServiceImpl.handle
tcpros_service.ServiceImpl.handle = _recording_handle
connections: list = []


def reregister():
    """As a restarted controller: the activate_cmd service and every connection to it closed (rospy
    itself keeps serving a persistent connection after shutdown), registered anew 0.5 s later."""
    time.sleep(0.05)             # the reply to the call that triggered this goes out first
    services["activate_cmd"].shutdown()
    for c in connections:
        c.close()
    time.sleep(0.5)
    services["activate_cmd"] = rospy.Service(C + "/activate_cmd", Command, on_cmd)


def controller_loads():
    """The controller's services come after ``controller_after`` s; with ``compiling`` the control node
    says on rosout that it compiles the task meanwhile (as qp/codegen.py does on a first start)."""
    from rosgraph_msgs.msg import Log
    pub = rospy.Publisher("/rosout_agg", Log, queue_size=10)
    t_end = time.monotonic() + float(opt.get("controller_after", 0.0))
    if opt.get("compiling_param"):
        rospy.set_param("/etasl_control_node/compiling", "compiling task peg_in_hole.py (first run; cached afterwards)")
    while opt.get("compiling") and time.monotonic() < t_end:
        pub.publish(Log(level=Log.WARN, name="/etasl_control_node",
                        msg="compiling task peg_in_hole.py (first run; cached afterwards in /tmp/x)"))
        time.sleep(0.3)
    time.sleep(max(0.0, t_end - time.monotonic()))
    services["activate_cmd"] = rospy.Service(C + "/activate_cmd", Command, on_cmd)
    if opt.get("compiling"):
        pub.publish(Log(level=Log.WARN, name="/etasl_control_node", msg="compiled task peg_in_hole.py in 3.0 s"))
    if opt.get("compiling_param"):
        rospy.set_param("/etasl_control_node/compiling", "")


if opt.get("controller_after"):
    threading.Thread(target=controller_loads, daemon=True).start()
else:
    services["activate_cmd"] = rospy.Service(C + "/activate_cmd", Command, on_cmd)

# control node: hardware state and list_controllers ---------------------------------
from etasl_ros_control.msg import ControllerState  # noqa: E402
from etasl_ros_control.srv import ListControllers, ListControllersResponse  # noqa: E402

hw_pub = rospy.Publisher("/etasl_control_node/hardware_state", String, queue_size=1, latch=True)
robot_after = opt.get("robot_after", 0.0)
hw_state = {"running": robot_after == 0.0}
hw_pub.publish(String("running" if hw_state["running"] else "waiting for robot: no RSI datagram on 0.0.0.0:49152"))


def robot_connects():
    hw_state["running"] = True
    hw_pub.publish(String("running"))


if robot_after:  # None: the robot never comes
    threading.Timer(float(robot_after), robot_connects).start()


def on_list(_):
    state = "running" if hw_state["running"] else "initialized"
    return ListControllersResponse(controller=[ControllerState(name=C.strip("/"), state=state,
                                                               type="etasl_ros_control/EtaslController",
                                                               claimed_resources=[])])


rospy.Service("/controller_manager/list_controllers", ListControllers, on_list)

# gripper ----------------------------------------------------------------------
g_pub = rospy.Publisher("/Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, queue_size=10)
g_state = {"act": 0, "pr": 0, "commands": 0}


def on_grip(m):
    g_state["commands"] += 1
    if opt.get("error_on_release") and g_state["pr"] >= 128 and m.rPR < 128:
        ev_pub.publish(String("error: input 'netft_data' is stale (1.00 s)"))   # while the machine waits on the gripper
    g_state.update(act=m.rACT, pr=m.rPR)


rospy.Subscriber("/Robotiq2FGripperRobotOutput", Robotiq2FGripper_robot_output, on_grip)


def gripper_loop():
    t_close = None
    while not rospy.is_shutdown():
        closing = g_state["pr"] >= 128
        flt = 0x07 if (closing and opt.get("gripper_fault")) else 0
        # comm_fault_s: the driver reports 0x09 (no communication) that long from the first close
        if closing and t_close is None:
            t_close = time.monotonic()
        if t_close is not None and time.monotonic() - t_close < float(opt.get("comm_fault_s", 0.0)):
            flt = 0x09
        obj = (3 if opt.get("no_object") else 2) if closing else 3
        g_pub.publish(Robotiq2FGripper_robot_input(gACT=g_state["act"], gGTO=1, gSTA=3 if g_state["act"] else 0,
                                                   gOBJ=obj, gFLT=flt, gPR=g_state["pr"], gPO=g_state["pr"], gCU=0))
        time.sleep(0.02)


threading.Thread(target=gripper_loop, daemon=True).start()

# camera -------------------------------------------------------------------------
parts = [f"peg_{i}" for i in range(1, 6)] + ["bar"]
cam = {p: rospy.Publisher(f"/camera/parts/{p}", PoseStamped, queue_size=20) for p in parts}


scan_calls = [0]


def publish_scan():
    for k, p in enumerate(parts):
        m = PoseStamped()
        m.header.stamp, m.header.frame_id = rospy.Time.now(), "camera_frame"
        m.pose.position.x, m.pose.orientation.w = 0.1 * k, 1.0
        cam[p].publish(m)


def on_scan(_):
    scan_calls[0] += 1
    publish_scan()
    return TriggerResponse(success=True, message="")


if not opt.get("no_scan_service"):
    rospy.Service("/scene_simulator/scan", Trigger, on_scan)
if opt.get("camera_stream_hz"):
    def stream():
        while not rospy.is_shutdown():
            publish_scan()
            time.sleep(1.0 / float(opt["camera_stream_hz"]))
    threading.Thread(target=stream, daemon=True).start()
averaged = {}


def on_averaged(m, part):
    averaged[part] = [m.header.frame_id, m.pose.position.x, m.pose.position.y, m.pose.position.z]


for p in parts:
    rospy.Subscriber(f"/camera/averaged/{p}", PoseStamped, on_averaged, callback_args=p)

done = threading.Event()
result = {}


def on_result(m):
    result.update(json.loads(m.data))
    done.set()


rospy.Subscriber("/peg_sequence/result", String, on_result)
print("READY", flush=True)
done.wait(45.0)
with lock:
    print(json.dumps({"result": result, "commands": commands, "gripper_commands": g_state["commands"],
                      "scan_calls": scan_calls[0], "averaged": averaged}), flush=True)
