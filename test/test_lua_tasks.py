"""eTaSL Lua task files (taskfile.lua_task / lua_api) through the real engine: the Lua twins of the
Python tasks give the same final state, the thesis listings run, errors name the file and line,
eTaSL's names and calling conventions, monitor actions, and the controller loading a .lua task."""
from __future__ import annotations

import glob
import math
import os

import numpy as np
import pytest

from etasl_ros_control.exceptions import TaskDefinitionError
from etasl_ros_control.limits import JointLimitsArrays, load_joint_limits
from etasl_ros_control.solver import SolverConfig, TaskSolver
from etasl_ros_control.task import TaskContext
from etasl_ros_control.task.monitors import monitor_action
from etasl_ros_control.taskfile import load_task_file

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TASKS = os.path.join(REPO, "config", "tasks")
JOINTS = [f"joint_a{i}" for i in range(1, 7)]
HOME = np.radians([0.0, -90.0, 90.0, 0.0, 90.0, 0.0])
DT = 0.004
with open(os.path.join(REPO, "urdf", "kr6r900sixx.urdf")) as _fh:
    URDF = _fh.read()
LIMITS = JointLimitsArrays.from_limits(load_joint_limits(JOINTS, os.path.join(REPO, "config", "joint_limits.yaml")))
FREE = JointLimitsArrays([], np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0))


def load(path, joints=JOINTS, **params):
    ctx = TaskContext(joints, robot_description=URDF if joints else None)
    g = load_task_file(ctx, str(path), **params)
    return ctx, g


def lua(tmp_path, src, joints=(), name="task.lua", **params):
    p = tmp_path / name
    p.write_text(src)
    return load(p, list(joints), **params)


def solver_for(ctx, limits=None):
    s = TaskSolver(ctx, limits if limits is not None else (LIMITS if ctx.joint_names else FREE), DT,
                   SolverConfig(codegen=False))
    for cmd in ctx.initial_commands:
        assert s.activate_cmd(cmd) == (True, "")
    return s


def run(s, cycles, q0, activate=(), inputs=None):
    """The loop of etasl_run (update, q += qdot dt), ``inputs`` set right after the start (after the
    feature initialisation); returns q, features, events [(cycle, payload)]."""
    q = np.array(q0, dtype=float)
    s.start(q, 0.0)
    for cmd in activate:
        assert s.activate_cmd(cmd)[0], cmd
    for k, v in (inputs or {}).items():
        s.set_input(k, v)
    events = []
    for k in range(cycles):
        s.update(q, k * DT)
        q = q + s.qdot * DT
        events += [(k, e) for e in s.events]
    return q, s.features.copy(), events


# -- the Lua twins of the Python tasks ---------------------------------------------------------
TWINS = sorted(os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(TASKS, "*.lua")))
# activations that make each task move (the same for both languages), cycles
SCENARIOS = {
    "peg_in_hole": (["+global.pickup_lineup_1"], 500),
    "demo_frame_target": (["+global.circle"], 1200),      # its monitor switches to hold at 4 s
    "laser_path": ([], 500),
    "task_switching": ([], 600),                         # align is active from the file; switches to touch
}


def test_every_lua_task_has_a_python_twin_and_a_scenario():
    assert len(TWINS) >= 4 and "peg_in_hole" in TWINS
    for name in TWINS:
        assert os.path.exists(os.path.join(TASKS, name + ".py")), name
        assert name in SCENARIOS, name


def _spec(ctx):
    return {"groups": ctx.groups, "rows": [(r.name, r.group, r.priority, r.equality) for r in ctx.rows],
            "monitors": [(m.name, m.group, m.lower, m.upper, m.actionname, m.argument) for m in ctx.monitors],
            "inputs": {n: s.type for n, s in ctx.inputs.items()}, "outputs": {n: t for n, (t, _) in ctx.outputs.items()},
            "initial": ctx.initial_commands, "latches": len(ctx.latches), "features": [f.name for f in ctx.features]}


@pytest.mark.parametrize("name", TWINS)
def test_lua_twin_has_the_python_tasks_specification(name):
    a, _ = load(os.path.join(TASKS, name + ".lua"))
    b, _ = load(os.path.join(TASKS, name + ".py"))
    assert _spec(a) == _spec(b)
    for n, spec in a.inputs.items():
        assert np.allclose(spec.default, b.inputs[n].default, atol=1e-12), n


@pytest.mark.parametrize("name", TWINS)
def test_lua_twin_reaches_the_python_final_state(name):
    activate, cycles = SCENARIOS[name]
    res = []
    for ext in ("lua", "py"):
        ctx, _ = load(os.path.join(TASKS, f"{name}.{ext}"))
        res.append(run(solver_for(ctx), cycles, HOME, activate))
    (qa, fa, ea), (qb, fb, eb) = res
    assert np.max(np.abs(qa - HOME)) > 1e-3, "the scenario must move the robot"
    assert np.allclose(qa, qb, atol=1e-9, rtol=0) and np.allclose(fa, fb, atol=1e-9, rtol=0)
    assert ea == eb


def test_peg_in_hole_lua_geometry_is_the_layouts():
    """The Lua task writes config/peg_layout.yaml's numbers itself: its hole and peg frames must be the layout's."""
    from etasl_ros_control.devices.peg_geometry import load_layout
    layout = load_layout()
    ctx, g = load(os.path.join(TASKS, "peg_in_hole.lua"))
    s = solver_for(ctx)
    s.start(HOME, 0.0)
    s.update(HOME, 0.0)
    for i in range(5):
        T = s.output(f"peg_hole_{i + 1}")
        assert np.allclose(T[9:12], layout.T_base_holes[i][:3, 3], atol=1e-12)
        assert np.allclose(T[:9].reshape(3, 3, order="F"), layout.T_base_holes[i][:3, :3], atol=1e-12)
        P = ctx.inputs[f"peg{i + 1}_frame"].default
        assert np.allclose(P[9:12], layout.T_base_peg_in_slot(i)[:3, 3], atol=1e-12)
    assert g["LAYOUT"]["depth_target"] == pytest.approx(layout.insertion.depth_target)
    assert g["LAYOUT"]["table_top_z"] == pytest.approx(layout.table_top_z)


def test_peg_in_hole_lua_takes_task_params_like_python(tmp_path):
    a, _ = load(os.path.join(TASKS, "peg_in_hole.lua"), task_params={"n_pegs": 2})
    b, _ = load(os.path.join(TASKS, "peg_in_hole.py"), task_params={"n_pegs": 2})
    assert a.groups == b.groups and "global.insert_3" not in a.groups
    with pytest.raises(TaskDefinitionError, match=r"peg_in_hole.lua:\d+: .*unknown parameter 'nope'"):
        load(os.path.join(TASKS, "peg_in_hole.lua"), task_params={"nope": 1})


# -- thesis listings 3.2-3.5 and 5.2-5.4 ------------------------------------------------------
LISTINGS_3 = """
require("context")
d = Variable{
  context = ctx,
  name    = "d",
  vartype = "feature"
}
tgt = ctx:createInputChannelVector("tgt", Vector(0.3, 0.2, 0.1))
laserorigin = frame(vector(0.3, 0.2, 0.5))
laserpoint = laserorigin*translate_z(d)
Constraint{
    context = ctx,
    name    = "follow_path",
    expr    = tgt - origin(laserpoint),
    target  = vector(0.0, 0.0, 0.0),
    K       = 4,
    priority = 2
}
Monitor{
    context    = ctx,
    name       = "reached",
    expr       = norm(tgt - origin(laserpoint)),
    lower      = 1e-3,
    actionname = "exit",
    argument   = ""
}
"""


def test_thesis_listings_3_2_to_3_5_feature_variable_laser_and_monitor(tmp_path):
    """Without a robot only d moves: eTaSL's initialisation converges it before the start (spot on tgt,
    the monitor starts outside its band and stays quiet); a new target 0.1 m further arms the monitor
    (edge-triggered, Listing 3.5) and it fires once when the spot is within 1 mm."""
    ctx, _ = lua(tmp_path, LISTINGS_3)
    assert [f.name for f in ctx.features] == ["d"] and len(ctx.rows) == 3
    s = solver_for(ctx)
    s.start(np.zeros(0), 0.0)
    assert s.features[0] == pytest.approx(-0.4, abs=1e-4)         # origin z 0.5 + d = tgt z 0.1
    events = []
    for k in range(100):
        s.update(np.zeros(0), k * DT)
        events += s.events
    assert events == []
    s.set_input("tgt", np.array([0.3, 0.2, 0.0]))
    for k in range(100, 1500):
        s.update(np.zeros(0), k * DT)
        events += s.events
    assert s.features[0] == pytest.approx(-0.5, abs=1e-5)
    assert events == ["exit"]                                     # empty argument: exit alone, once


def test_thesis_listing_3_3_defaults_as_etasl(tmp_path):
    """Listing 3.3's optional fields: name, target (0), K (controller default), weight (1), priority (2)."""
    ctx, _ = lua(tmp_path, 'x = Variable{context=ctx, name="x", initial=1.0}\n'
                           'Constraint{context=ctx, expr=x}\n'
                           'Constraint{context=ctx, name="r", expr=x, target=0.5, K=2, weight=3, priority=1}\n')
    c0, c1 = ctx.rows
    assert c0.priority == 2 and c0.weight == 1.0 and c0.K is None and c0.equality
    assert c1.name == "r" and c1.priority == 1 and c1.weight == 3.0


LISTINGS_5 = """
require("context")
require("geometric3")
x = {}
for i, n in ipairs({"px", "py", "pz", "wx", "wy", "wz"}) do x[i] = Variable{context=ctx, name=n, initial=0.1 * i} end
body = frame(rot_x(x[4]) * rot_y(x[5]) * rot_z(x[6]), vector(x[1], x[2], x[3]))
hole = ctx:createInputChannelVector("hole")
ctx:pushGroup("line_up")
Concentric{
  context = ctx,
  name    = "peg_axis",
  K       = 4,
  weight  = 1,
  priority = 2,
  point_a = hole,
  dir_a   = vector(0.0, 0.0, 1.0),
  point_b = origin(body),
  dir_b   = unit_z(rotation(body))
}
Monitor{
    context    = ctx,
    name       = "lined_up",
    expr       = distance_point_line(origin(body), hole, vector(0.0, 0.0, 1.0)),
    lower      = 1e-3,
    actionname = "exit",
    argument   = "+global.touch -global.line_up"
}
ctx:popGroup()
ctx:pushGroup("touch")
Tangent_plane_sphere{
  context = ctx,
  name    = "ball_on_plane",
  K       = 4,
  priority = 2,
  point_a = vector(0.0, 0.0, -0.2),
  dir_a   = vector(0.0, 0.0, 1.0),
  center  = origin(body),
  r       = 0.05
}
ctx:popGroup()
ctx:activate_cmd("+global.line_up")
"""


def test_thesis_listings_5_2_to_5_4_mates_and_task_switching_monitor(tmp_path):
    """A free body (its 6 feature variables converge in eTaSL's initialisation, so the monitor starts quiet):
    the hole axis moves by 0.1 m, Concentric (5.2) lines the body up again, the task-switching monitor
    (5.4) switches in the firing cycle to the group with Tangent_plane_sphere (5.3)."""
    ctx, _ = lua(tmp_path, LISTINGS_5)
    s = solver_for(ctx)
    assert s.active_groups == ["global", "global.line_up"]        # ctx:activate_cmd at load
    s.start(np.zeros(0), 0.0)
    s.set_input("hole", np.array([0.1, 0.0, 0.0]))
    events, switched = [], None
    for k in range(3000):
        s.update(np.zeros(0), k * DT)
        if s.events:
            events += s.events
            switched = switched if switched is not None else k
    assert events == ["exit", "+global.touch -global.line_up"]
    assert s.active_groups == ["global", "global.touch"]
    assert s.features[2] == pytest.approx(-0.15, abs=1e-4)        # centre r = 0.05 above the plane z = -0.2
    assert math.hypot(s.features[0] - 0.1, s.features[1]) < 2e-3  # still near the axis it was lined up on


def test_lua_listings_match_their_python_form(tmp_path):
    """Listings 5.2-5.4 in Python (thesis calling convention as keyword arguments): same final state."""
    py = tmp_path / "l5.py"
    py.write_text(
        'x = [Variable(ctx, name=n, initial=0.1 * (i + 1)) for i, n in enumerate(["px", "py", "pz", "wx", "wy", "wz"])]\n'
        'body = frame(rot_x(x[3]) * rot_y(x[4]) * rot_z(x[5]), vector(x[0], x[1], x[2]))\n'
        'hole = ctx.create_input("hole", "Vector")\n'
        'with ctx.group("line_up"):\n'
        '    Concentric(context=ctx, name="peg_axis", K=4, weight=1, priority=2, point_a=hole,\n'
        '               dir_a=vector(0.0, 0.0, 1.0), point_b=origin(body), dir_b=unit_z(rotation(body)))\n'
        '    Monitor(ctx, name="lined_up", expr=distance_point_line(origin(body), hole,\n'
        '            vector(0.0, 0.0, 1.0)), lower=1e-3, actionname="exit", argument="+global.touch -global.line_up")\n'
        'with ctx.group("touch"):\n'
        '    Tangent_plane_sphere(context=ctx, name="ball_on_plane", K=4, priority=2, point_a=vector(0.0, 0.0, -0.2),\n'
        '                         dir_a=vector(0.0, 0.0, 1.0), center=origin(body), r=0.05)\n'
        'ctx.activate_cmd("+global.line_up")\n')
    out = []
    for ctx in (lua(tmp_path, LISTINGS_5)[0], load(py, [])[0]):
        out.append(run(solver_for(ctx), 2000, np.zeros(0), inputs={"hole": np.array([0.1, 0.0, 0.0])}))
    assert np.allclose(out[0][1], out[1][1], atol=1e-9, rtol=0) and out[0][2] == out[1][2]
    assert [e for _, e in out[0][2]] == ["exit", "+global.touch -global.line_up"]


# -- errors name the file and line -----------------------------------------------------------------
def test_unknown_argument_names_file_line_and_valid_names(tmp_path):
    with pytest.raises(TaskDefinitionError) as e:
        lua(tmp_path, 'x = Variable{context=ctx, name="x"}\n\nConstraint{context=ctx, expr=x, tagret=1}\n',
            name="peg.lua")
    msg = str(e.value)
    assert msg.startswith(str(tmp_path / "peg.lua") + ":3: unknown argument 'tagret' to Constraint; valid: ")
    assert "target" in msg and "priority" in msg


def test_lua_runtime_and_syntax_errors_name_file_and_line(tmp_path):
    with pytest.raises(TaskDefinitionError, match=r"bad\.lua:2: .*arithmetic"):
        lua(tmp_path, "local a = 1\nlocal b = a + nil_global\n", name="bad.lua")
    with pytest.raises(TaskDefinitionError, match=r"syn\.lua:1: "):
        lua(tmp_path, "x = = 1\n", name="syn.lua")
    # an operator's error: the line of the expression (inside the function that evaluates it)
    with pytest.raises(TaskDefinitionError, match=r"helper\.lua:2: operator \*: .*Vector \* Vector"):
        lua(tmp_path, "local function f(a, b)\n  return a * b\nend\nlocal v = f(vector(1,0,0), vector(0,1,0))\n",
            name="helper.lua")


def test_error_inside_a_lua_function_points_at_the_call_line(tmp_path):
    src = "local function place(p)\n  Constraint{context=ctx, expr=p, bogus=1}\nend\nplace(vector(1,2,3))\n"
    with pytest.raises(TaskDefinitionError, match=r"fn\.lua:2: unknown argument 'bogus'"):
        lua(tmp_path, src, name="fn.lua")


def test_require_provided_modules_and_a_missing_one(tmp_path):
    ctx, _ = lua(tmp_path, 'require("context")\nrequire("geometric")\nrequire("geometric3")\n'
                           'require("velocities")\nrequire("libexpressiongraph_velocities")\n')
    lua(tmp_path, 'require("output_utils")\nrequire("collision")\n')     # the thesis files' modules
    with pytest.raises(TaskDefinitionError, match=r"req\.lua:2: module 'kdl_collision' is not provided"):
        lua(tmp_path, 'require("context")\nrequire("kdl_collision")\n', name="req.lua")


def test_require_a_lua_module_next_to_the_task(tmp_path):
    (tmp_path / "mylib.lua").write_text("local M = {}\nfunction M.two() return constant(2.0) end\nreturn M\n")
    ctx, g = lua(tmp_path, 'local m = require("mylib")\nv = m.two() * 3\n')
    import casadi as ca
    assert float(ca.DM(g["v"].sx)) == 6.0


def test_geometric3_empty_and_mirrored_calls_print_the_usage(tmp_path):
    with pytest.raises(TaskDefinitionError) as e:
        lua(tmp_path, 'require("geometric3")\nConcentric{}\n', name="g.lua")
    msg = str(e.value)
    assert "g.lua:2: Concentric: missing arguments" in msg and "Concentric{" in msg and "point_a = <" in msg
    with pytest.raises(TaskDefinitionError, match=r"m\.lua:1: Coincident_line_point does not exist: use "
                                                  r"Coincident_point_line(.|\n)*Coincident_point_line\{"):
        lua(tmp_path, 'Coincident_line_point{context=ctx}\n', name="m.lua")


def test_controller_style_load_of_a_bad_lua_task_reports_file_line(tmp_path):
    """In-process EtaslController: the Lua error fails the load with file:line; start aborts, nothing raises."""
    from etasl_ros_control.control.controller_base import ControllerEnv
    from etasl_ros_control.control.controller_manager import ControllerManager
    from etasl_ros_control.hardware.integrator import IntegratorHW
    bad = tmp_path / "bad.lua"
    bad.write_text('require("context")\nx = Variable{context=ctx, name="x"}\nConstraint{context=ctx, exp=x}\n')
    good = tmp_path / "good.lua"
    good.write_text('require("context")\nctx:pushGroup("g")\nConstraint{context=ctx, name="c", '
                    'expr=ctx:getScalarExpr("joint_a1"), target=0.1, K=4}\nctx:popGroup()\nctx:activate_cmd("+g")\n')
    hw = IntegratorHW(JOINTS, realtime=False)
    hw.init()
    env = ControllerEnv(limits=LIMITS, robot_description=URDF)
    params = {n: {"type": "etasl_ros_control/EtaslController", "joints": JOINTS, "task_specification": str(p)}
              for n, p in (("bad", bad), ("good", good))}
    m = ControllerManager(hw, params.get, env)
    assert m.load_controller("bad")
    c = m.get("bad")
    assert c.solver is None and c._fault.startswith(f"task load failed: {bad}:3: unknown argument 'exp'")
    assert m.load_controller("good")
    assert m.get("good").solver.active_groups == ["global", "global.g"]   # the file's ctx:activate_cmd


# -- names and calling conventions ---------------------------------------------------------------
def test_operators_numbers_and_concat(tmp_path):
    src = """
    a = constant(2.0)
    s = 1 + a * 3 - a / 4 + (-a) + a ^ 2
    v = vector(1, 2, 3) * 2 + vector(1, 1, 1) - Vector(0.5, 0.5, 0.5)
    w = 2 * v / 4
    R = rot_z(pi / 2)
    p = R * vector(1, 0, 0)
    F = frame(R, vector(0, 0, 1)) * vector(1, 0, 0)
    txt = "s = " .. s
    tw = twist(vector(1, 0, 0), vector(0, 0, 1)) / 2
    x, y, z = getRPY(rot_y(0.2) * rot_x(0.1))
    m = maximum(a, 5) + minimum(a, 5) + near_zero(a - 2, 1e-9, 10, 20)
    """
    import casadi as ca
    _, g = lua(tmp_path, src)

    def val(e):
        return np.array(ca.DM(e.flat())).ravel()
    assert val(g["s"])[0] == pytest.approx(1 + 6 - 0.5 - 2 + 4)
    assert np.allclose(val(g["v"]), [2.5, 4.5, 6.5]) and np.allclose(val(g["w"]), [1.25, 2.25, 3.25])
    assert np.allclose(val(g["p"]), [0, 1, 0], atol=1e-12) and np.allclose(val(g["F"]), [0, 1, 1], atol=1e-12)
    assert g["txt"] == "s = expression_double(8.5)"
    assert np.allclose(val(g["tw"]), [0.5, 0, 0, 0, 0, 0.5])
    assert (val(g["x"])[0], val(g["y"])[0]) == (pytest.approx(0.1), pytest.approx(0.2))
    assert val(g["m"])[0] == pytest.approx(5 + 2 + 10)


def test_ctx_methods_inputs_outputs_groups_and_scalar_exprs(tmp_path):
    src = """
    s = ctx:createInputChannelScalar("s", 2.5)
    v = ctx:createInputChannelVector("v", Vector(1, 2, 3))
    r = ctx:createInputChannelRotation("r", Rotation.RotZ(0.5))
    f = ctx:createInputChannelFrame("f", Frame(Rotation.RPY(0.1, 0.2, 0.3), Vector(4, 5, 6)))
    tw = ctx:createInputChannelTwist("tw")
    w = ctx:createInputChannelWrench("w", Wrench(Vector(1, 0, 0), Vector(0, 0, 2)))
    ctx:setOutputExpression("sum", s + coord_x(v))
    ctx:pushGroup("a")
    ctx:pushGroup("b")
    Constraint{context=ctx, name="in_b", expr=ctx:getScalarExpr("joint_a2") - s}
    ctx:popGroup()
    Constraint{context=ctx, name="in_a", expr=ctx:getScalarExpr("time")}
    ctx:popGroup()
    """
    ctx, _ = lua(tmp_path, src, joints=JOINTS)
    assert {n: i.type for n, i in ctx.inputs.items()} == {"s": "Scalar", "v": "Vector", "r": "Rotation",
                                                           "f": "Frame", "tw": "Twist", "w": "Wrench"}
    assert ctx.inputs["s"].default[0] == 2.5 and list(ctx.inputs["v"].default) == [1, 2, 3]
    assert np.allclose(ctx.inputs["w"].default, [1, 0, 0, 0, 0, 2]) and np.allclose(ctx.inputs["tw"].default, 0)
    assert np.allclose(ctx.inputs["f"].default[9:], [4, 5, 6])
    # nested pushGroup: every group is global.<name> (activate_cmd's names), the innermost open one counts
    assert [(r.name, r.group) for r in ctx.rows] == [("in_b", "global.b"), ("in_a", "global.a")]
    assert list(ctx.outputs) == ["sum"]
    with pytest.raises(TaskDefinitionError, match=r"pop\.lua:1: popGroup without a matching pushGroup"):
        lua(tmp_path, "ctx:popGroup()\n", name="pop.lua")
    with pytest.raises(TaskDefinitionError, match=r"dot\.lua:1: 'pushGroup' is a method: call it with ':'"):
        lua(tmp_path, 'ctx.pushGroup("x")\n', name="dot.lua")


def test_load_time_activate_cmd_must_name_declared_groups(tmp_path):
    with pytest.raises(TaskDefinitionError, match=r"act\.lua:2: ctx:activate_cmd\('\+global\.nope'\): unknown group"):
        lua(tmp_path, 'ctx:pushGroup("yes")\nctx:activate_cmd("+global.nope")\nctx:popGroup()\n', name="act.lua")


def test_urdfexpr_frames_match_the_kinematics_and_read_from_param(tmp_path):
    src = """
    local u = UrdfExpr()
    u:readFromParam("/robot_description")
    u:addTransform("ee", "tool0", "base_link")
    u:addTransform("l3", "link_3", "base_link")
    r = u:getExpressions(ctx)
    names = u:getAllJointNames()
    ee = r.ee
    """
    ctx, g = lua(tmp_path, src, joints=JOINTS)
    assert g["names"] == JOINTS
    ref = ctx.robot().frame("tool0", "base_link")
    import casadi as ca
    f = ca.Function("f", [ca.vertcat(*[v.sx for v in ctx.robot_variables])], [g["ee"].flat() - ref.flat()])
    assert np.max(np.abs(np.array(f(HOME + 0.1)))) < 1e-12
    seen = []
    ctx2 = TaskContext(JOINTS)       # no robot_description: the reader answers
    p = tmp_path / "param.lua"
    p.write_text('local u = UrdfExpr()\nu:readFromParam("/my_robot")\nu:addTransform("t", "tool0", "base_link")\n'
                 'e = u:getExpressions(ctx).t\n')
    load_task_file(ctx2, str(p), read_param=lambda n: seen.append(n) or URDF)
    assert seen == ["/my_robot"]
    with pytest.raises(TaskDefinitionError, match=r"param\.lua:2: readFromParam: ROS parameter '/my_robot'"):
        load_task_file(TaskContext(JOINTS), str(p))


def test_urdfexpr_joint_names_in_chain_order_of_the_used_transforms(tmp_path):
    src = """
    local u = UrdfExpr()
    u:readFromParam("/robot_description")
    u:addTransform("l3", "link_3", "link_2")
    names3 = u:getAllJointNames()
    u:addTransform("ee", "tool0", "link_4")
    names = u:getAllJointNames()
    """
    _, g = lua(tmp_path, src, joints=JOINTS)
    # joints above both ends of each transform, root first, each once (fixed joints left out)
    assert g["names3"] == JOINTS[:3]
    assert g["names"] == JOINTS
    with pytest.raises(TaskDefinitionError, match=r"bad\.lua:4: frame 'nolink' not found; valid frames: base_link"):
        lua(tmp_path, 'local u = UrdfExpr()\nu:readFromParam("/robot_description")\n'
                      'u:addTransform("x", "nolink", "base_link")\nn = u:getAllJointNames()\n', joints=JOINTS,
            name="bad.lua")


def test_initial_value_latches_at_group_activation_and_make_constant_keeps_the_value(tmp_path):
    src = """
    x = Variable{context=ctx, name="x", initial=0.0}
    Constraint{context=ctx, name="drive", expr=x - time, K=20}
    ctx:pushGroup("g")
    x0 = initial_value(time, x)
    ctx:popGroup()
    ctx:setOutputExpression("x0", x0)
    ctx:setOutputExpression("mc", make_constant(x * 2))
    """
    ctx, _ = lua(tmp_path, src)
    s = solver_for(ctx)
    s.start(np.zeros(0), 0.0)
    for k in range(250):
        s.update(np.zeros(0), k * DT)
    assert s.activate_cmd("+g")[0]
    x_at = s.features[0]
    for k in range(250, 500):
        s.update(np.zeros(0), k * DT)
    assert s.output("x0")[0] == pytest.approx(x_at, abs=5e-3)   # latched from the last evaluation and s.features[0] > x_at + 0.5
    assert s.output("mc")[0] == pytest.approx(2 * s.features[0], abs=0.1)


def test_box_constraint_and_velocity_limits_bound_the_speed(tmp_path):
    """BoxConstraint: hard |d q_a1/dt| <= 0.05; VelocityLimits (eTaSL's velocities.lua, soft by default)
    on the tool origin: |v| <= 0.1 m/s (per-axis box of 0.1/sqrt(3))."""
    src = """
    require("velocities")
    local u = UrdfExpr()
    u:readFromParam("/robot_description")
    u:addTransform("tool", "tool0", "base_link")
    local tool = u:getExpressions(ctx).tool
    BoxConstraint{context=ctx, var_name="joint_a1", lower=-0.05, upper=0.05}
    VelocityLimits{context=ctx, name="tool_speed", expr=origin(tool), limit=0.1, weight=1e4}
    Constraint{context=ctx, name="go", expr=origin(tool), target=origin(tool * translate_x(0.3)) - vector(0, 0.3, 0) * 0
               + vector(0, 0.3, 0), K=10}
    ctx:setOutputExpression("p", origin(tool))
    """
    src = src.replace("origin(tool * translate_x(0.3)) - vector(0, 0.3, 0) * 0\n               + vector(0, 0.3, 0)",
                      "vector(0.3, 0.3, 0.6)")
    ctx, _ = lua(tmp_path, src, joints=JOINTS)
    assert [r.name for r in ctx.rows][:4] == ["box_joint_a1", "tool_speed_x", "tool_speed_y", "tool_speed_z"]
    s = solver_for(ctx)
    q = HOME.copy()
    s.start(q, 0.0)
    s.update(q, 0.0)
    p_prev = s.output("p")
    vmax, a1 = 0.0, 0.0
    for k in range(1, 400):
        q = q + s.qdot * DT
        a1 = max(a1, abs(s.qdot[0]))
        s.update(q, k * DT)
        p = s.output("p")
        vmax = max(vmax, np.linalg.norm(p - p_prev) / DT)
        p_prev = p
    assert a1 <= 0.05 + 1e-9
    assert 0.05 < vmax <= 0.1 * 1.02


def test_velocity_limits_on_a_rotation_is_an_error(tmp_path):
    with pytest.raises(TaskDefinitionError, match=r"vl\.lua:1: VelocityLimits: 'expr' must be a Scalar or Vector"):
        lua(tmp_path, "VelocityLimits{context=ctx, expr=rot_x(0.1), limit=1}\n", name="vl.lua")


def test_lua_reaches_no_python_attribute(tmp_path):
    with pytest.raises(TaskDefinitionError):
        lua(tmp_path, "x = ctx.__h\ny = python.eval('1')\n")


# -- monitor actions ---------------------------------------------------------------------------------
def test_monitor_action_semantics():
    class M:
        def __init__(self, a, arg=None):
            self.actionname, self.argument = a, arg
    assert monitor_action(M("exit")) == (("exit",), None)
    assert monitor_action(M("exit", "-global.a +global.b")) == (("exit", "-global.a +global.b"), "-global.a +global.b")
    assert monitor_action(M("activate", "+global.b")) == ((), "+global.b")
    assert monitor_action(M("event", "ten_seconds")) == (("event", "ten_seconds"), None)
    assert monitor_action(M("my_event")) == (("my_event",), None)


def test_monitor_actions_in_a_run(tmp_path):
    """exit: publishes exit + argument and switches; activate: switches silently; event: name + argument."""
    src = """
    x = Variable{context=ctx, name="x", initial=0.0}
    Constraint{context=ctx, name="drive", expr=x - time, K=50}
    ctx:pushGroup("a")
    Monitor{context=ctx, name="to_b", expr=x, upper=0.2, actionname="exit", argument="-global.a +global.b"}
    ctx:popGroup()
    ctx:pushGroup("b")
    Monitor{context=ctx, name="to_c", expr=x, upper=0.4, actionname="activate", argument="-global.b +global.c"}
    ctx:popGroup()
    ctx:pushGroup("c")
    Monitor{context=ctx, name="tick", expr=x, upper=0.6, actionname="event", argument="six_tenths"}
    ctx:popGroup()
    ctx:activate_cmd("+global.a")
    """
    ctx, _ = lua(tmp_path, src)
    q, f, events = run(solver_for(ctx), 300, np.zeros(0))
    assert [e for _, e in events] == ["exit", "-global.a +global.b", "event", "six_tenths"]
    with pytest.raises(TaskDefinitionError, match=r"act\.lua:1: monitor 'm': actionname 'activate' needs an argument"):
        lua(tmp_path, 'Monitor{context=ctx, name="m", expr=time, upper=1, actionname="activate"}\n', name="act.lua")


# -- cad_to_task writes Lua ----------------------------------------------------------------------------
def test_cad_to_task_lua_output_is_the_python_task(tmp_path):
    """-o x.lua writes eTaSL Lua (the same task as the Python writer's); --format overrides the suffix."""
    from etasl_ros_control.nodes.cad_to_task import run as cli
    mates = os.path.join(REPO, "config", "cad", "pegbar.mates.yaml")
    assert cli([mates, "-o", str(tmp_path / "t.lua")]) == 0
    assert cli([mates, "-o", str(tmp_path / "t.py")]) == 0
    assert cli([mates, "-o", str(tmp_path / "forced.lua"), "--format", "py"]) == 0
    assert (tmp_path / "forced.lua").read_text() == (tmp_path / "t.py").read_text()
    assert (tmp_path / "t.lua").read_text().count("Concentric(insert_law{") >= 1
    res = []
    for f in ("t.lua", "t.py"):
        ctx = TaskContext([])
        g = load_task_file(ctx, str(tmp_path / f), mode="free")
        res.append((ctx, g))
    (a, ga), (b, gb) = res
    assert _spec(a) == _spec(b)
    assert [tuple(s[:2]) for s in ga["SEQUENCE"]] == [tuple(s[:2]) for s in gb["SEQUENCE"]]
    first = ga["SEQUENCE"][0][0]
    runs = [run(solver_for(c), 400, np.zeros(0), ["+global." + first]) for c in (a, b)]
    assert np.max(np.abs(runs[0][1])) > 1e-3
    assert np.allclose(runs[0][1], runs[1][1], atol=1e-9, rtol=0) and runs[0][2] == runs[1][2]


def test_peg_in_hole_compliant_insert_twins_agree():
    """compliant_insert: the same rows and monitors in both twins, and the same motion while a moment
    about the tip and an axial load act (the tool turns with the moment, the push is limited)."""
    tp = {"compliant_insert": True, "n_pegs": 1}
    a, _ = load(os.path.join(TASKS, "peg_in_hole.lua"), task_params=tp)
    b, _ = load(os.path.join(TASKS, "peg_in_hole.py"), task_params=tp)
    assert _spec(a) == _spec(b)
    assert {"insert_1_moment_x", "insert_1_moment_y", "insert_1.depth"} <= {r.name.split("[")[0] for r in b.rows}
    assert "insert_1_timeout" in {m.name for m in b.monitors}
    res = []
    for ctx in (a, b):
        s = solver_for(ctx)
        q = np.array(HOME, dtype=float)
        s.start(q, 0.0)
        assert s.activate_cmd("+global.insert_1")[0]
        for k in range(150):
            # a load of 10 N against the push and a moment of 0.5 N m about the tool's x axis after 0.1 s
            w = np.array([0.0, 0.0, 10.0, 0.5, 0.0, 0.0]) if k > 25 else np.zeros(6)
            s.set_input("netft_data", w)
            s.update(q, k * DT)
            q = q + s.qdot * DT
        res.append(q)
    assert np.max(np.abs(res[1] - HOME)) > 1e-3
    assert np.allclose(res[0], res[1], atol=1e-9, rtol=0)
