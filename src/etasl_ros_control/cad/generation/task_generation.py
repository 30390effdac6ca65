"""Assembly -> a readable, editable Python task file (and its sequence).

The generated file is an ordinary task file (``etasl_ros_control.task.load_task_file``
loads it) with the assembly's data at the top and one block of geometric3
calls per mate. Per moving part, in assembly order, groups:

* ``<part>_pick_approach``, ``<part>_pick`` (robot mode only): tool to the
  grasp frame of the part's camera pose (first 0.05 m back along the tool z);
* ``<part>_lift``: the part moves by its standoff along the removal direction
  from where it is (clears its support);
* ``<part>_approach``: the part to the approach pose (assembled pose moved by
  2 standoffs along the removal direction), coarse (5 mm);
* ``<part>_lineup``: the part to the line-up pose (1 standoff), fine
  (1e-4 m / 1e-3 rad);
* ``<part>_insert``: every mate of the part as a soft geometric3 constraint,
  which moves it along the free insertion direction; robot mode adds the
  force cap monitor (event ``<part>.force_cap``);
* (release: the sequence opens the gripper)
* ``<part>_retract`` (robot mode): the tool backs off by the standoff.

Each group has a monitor whose argument ``<part>.<phase>.done`` is the
event the sequence (``SEQUENCE`` in the file, run by
:mod:`etasl_ros_control.cad.runs.sequence`) waits for.

Inputs: ``<base>_frame`` and ``<part>_frame`` (Frame, camera poses in the
robot base frame), ``netft_data`` (Wrench on the tool, robot mode). Outputs:
``<part>_pose`` (Frame) per part.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ...exceptions import ConfigError
from ..analysis.dof_analysis import DofReport, format_report, mate_call
from ..analysis.directions import APPROACH_FACTOR, Direction
from ..model.assembly import Assembly

__all__ = ["generate_task", "generate_lua_task", "write_task", "task_format", "FORCE_CAP_N"]

FORCE_CAP_N = 40.0   #: default insertion force cap [N] (thesis Fig. 6.13: about 25 N on h6 pegs)

_G3_CODES = {0: "ALIGNED", 1: "ANTI_ALIGNED", 2: "CLOSEST"}


def _mates_at_insert(asm: Assembly, order: list[str], part: str) -> list[int]:
    """Indices of the mates of ``part`` with the base or a part placed before it: the ones that hold when it goes
    in (a mate with a later part is that part's to make)."""
    before = {asm.base, *order[:order.index(part)]}
    return [k for k, mate in enumerate(asm.mates) if part in mate.components
            and all(c == part or c in before for c in mate.components)]


def _free_list(dofs: list, R_b: np.ndarray) -> str:
    """The free DOFs of a part as task data: (t, w) in the base frame, the goal value, the name."""
    return "[" + ", ".join(f"({_v(R_b @ d.twist[:3])}, {_v(R_b @ d.twist[3:])}, {_f(d.value)}, {d.name!r})"
                           for d in dofs) + "]"


def _goal_tables(goals: dict, order: list[str]) -> tuple[dict, dict, set]:
    """Per part: insertion tolerance [m], goal pose ``T_asm_goal``, and the parts whose mates conflict.

    A conflicted part's goal is the analysis's least-squares fit, so it gets a looser tolerance
    (1e-4 m against 1e-5 m) and all its mates weighted alike, so the task converges there.
    """
    tol = {n: 1e-4 if goals[n].status == "best_fit" else 1e-5 for n in order}
    goal = {n: goals[n].T_asm_goal for n in order}
    conflicted = {n for n in order if goals[n].status == "best_fit"}
    return tol, goal, conflicted

def _f(x: float) -> str:
    v = float(x)
    if abs(v) < 1e-15:
        v = 0.0
    return repr(round(v, 12))


def _v(a) -> str:
    return "[" + ", ".join(_f(x) for x in np.asarray(a, dtype=float).ravel()) + "]"


def _m(T: np.ndarray, indent: str) -> str:
    rows = [_v(r) for r in np.asarray(T)]
    return "[" + (",\n" + indent + " ").join(rows) + "]"


def _guides(asm: Assembly, k: int, mover: str, direction: Direction, goals: dict) -> bool:
    """True when mate ``k`` already holds at the line-up pose (it guides the insertion; it does not drive it)."""
    from ..model.geometry import check_assembly
    poses = {n: c.T_asm_comp for n, c in asm.components.items()}
    poses.update({n: g.T_asm_goal for n, g in goals.items()})
    T = poses[mover].copy()
    T[:3, 3] += direction.removal * direction.standoff
    poses[mover] = T
    lin, ang = list(check_assembly(dataclasses.replace(asm, mates=[asm.mates[k]]), poses).values())[0]
    return lin < 1e-9 and ang < 1e-9


def _mate_block(asm: Assembly, k: int, mover: str, direction: Direction, goals: dict, conflicted: bool = False,
                lua: bool = False) -> str:
    m = asm.mates[k]
    call = mate_call(m)
    w = "W_GUIDE" if not conflicted and _guides(asm, k, mover, direction, goals) else "W_DRIVE"
    args = [f'context=ctx', f'name="{m.name}"', "K=K_INSERT", f"weight={w}", "priority=2"]
    if not lua:   # Lua: insert_law{...} adds the same fields to the table
        args.append("**INSERT_LAW")
    for arg, i in call.points.items():
        e = m.entities[i]
        pc, _ = e.in_component(asm.components[e.component].T_asm_comp)
        args.append(f"{arg}=F[\"{e.component}\"] * vector({_v(pc)[1:-1]})")
    for arg, (i, s) in call.dirs.items():
        e = m.entities[i]
        _, dc = e.in_component(asm.components[e.component].T_asm_comp)
        args.append(f"{arg}=rotation(F[\"{e.component}\"]) * vector({_v(dc * s)[1:-1]})")
    for arg, val in call.values.items():
        if arg in ("alignment", "side"):
            args.append(f"{arg}={_G3_CODES[val]}")
        else:
            args.append(f"{arg}={_f(val)}")
    ents = " - ".join(f"{e.ref_type}({e.component})" for e in m.entities)
    head = f"    {'--' if lua else '#'} {m.name}: {m.type} {ents}"
    if m.value is not None:
        head += f", value {m.value:.6g} {'rad' if m.type == 'angle' else 'm'}"
    if lua:   # eTaSL's table call: Name{key = value, ...}, the insertion law added by insert_law
        return head + "\n" + f"    {call.function}(insert_law{{" + (",\n" + " " * (16 + len(call.function))).join(args) \
            + "})"
    body = f"    {call.function}(" + (",\n" + " " * (5 + len(call.function))).join(args) + ")"
    return head + "\n" + body


def _prelude(asm: Assembly, report: DofReport, assumptions: list[str], goals: dict | None, indent: str):
    """What both writers start from: goals (solved when None), base part, T_base_asm, its rotation,
    the moving parts in assembly order, and the DOF report and assumptions as comment lines."""
    from ..analysis.goal import solve_goals
    goals = solve_goals(asm) if goals is None else goals
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    rep = "\n".join(indent + ln for ln in format_report(report).splitlines())
    ass = "\n".join(f"{indent}- {a}" for a in assumptions) or f"{indent}(none)"
    return goals, asm.base, Tb_inv, Tb_inv[:3, :3], asm.moving(), rep, ass


_TASK_BODY = '''

# One event per phase: the sequence activates the next group when it arrives; (group, event, gripper)
def make_sequence(mode):
    steps = []
    for p in PARTS:
        if mode == "robot":
            steps += [(p + "_pick_approach", p + ".pick_approach.done", None), (p + "_pick", p + ".pick.done", "close")]
        steps += [(p + "_lift", p + ".lift.done", None), (p + "_approach", p + ".approach.done", None),
                  (p + "_lineup", p + ".lineup.done", None),
                  (p + "_insert", p + ".insert.done", "open" if mode == "robot" else None)]
        if mode == "robot":
            steps.append((p + "_retract", p + ".retract.done", None))
    return steps


SEQUENCE = make_sequence(MODE)


def frame_error(Fa, Fb):
    """Position error [m] + 0.1 m/rad * rotation error of Fa w.r.t. Fb (a monitor value)."""
    return norm(origin(Fa) - origin(Fb)) + 0.1 * norm(get_rot_vec(rotation(Fa) * inv(rotation(Fb))))


LAW = dict(controller=CONTROLLER, max_velocity=VMAX, max_acceleration=AMAX) if CONTROLLER == "time_optimal" \
    else dict(controller=CONTROLLER)
# the mates drive the insertion with the same law, capped at the insertion speed
INSERT_LAW = dict(controller=CONTROLLER, max_velocity=INSERT_VMAX, max_acceleration=INSERT_AMAX) \
    if CONTROLLER == "time_optimal" else dict(controller=CONTROLLER)


def build(ctx):
    F = {BASE: ctx.create_input(BASE + "_frame", "Frame")}
    cam = {p: ctx.create_input(p + "_frame", "Frame") for p in PARTS}
    if MODE == "free":
        for p in PARTS:
            x = [ctx.feature_variable(f"{p}_{c}") for c in ("x", "y", "z", "rx", "ry", "rz")]
            F[p] = Frame(rot_x(x[3]) * rot_y(x[4]) * rot_z(x[5]) * rotation(cam[p]),
                         origin(cam[p]) + vector(x[0], x[1], x[2]))
    elif MODE == "robot":
        tool = ctx.robot().frame(TOOL_LINK)
        wrench = ctx.create_input("netft_data", "Wrench")
        for p in PARTS:
            F[p] = tool * inv(constant(PARTS[p]["T_part_grasp"]))
    else:
        raise ValueError(f"mode must be 'free' or 'robot', got {MODE!r}")
    for p in PARTS:
        ctx.output(p + "_pose", F[p])

    for p, d in PARTS.items():
        T_goal = F[BASE] * constant(PARTS[p]["T_base_part"])          # assembled pose (world)
        removal = rotation(F[BASE]) * vector(*[-v for v in d["insertion"]])
        lineup = translate(removal * d["standoff"]) * T_goal
        approach = translate(removal * (APPROACH * d["standoff"])) * T_goal
        if MODE == "robot":
            grasp = cam[p] * constant(PARTS[p]["T_part_grasp"])
            with ctx.group(p + "_pick_approach"):
                target = grasp * translate(vector(0.0, 0.0, -PICK_BACKOFF))
                ctx.constraint(name=p + "_pick_approach", expr=tool, target=target, K=K, **LAW)
                ctx.monitor(name=p + "_pick_approach", expr=frame_error(tool, target), lower=TOL_COARSE,
                            argument=p + ".pick_approach.done")
            with ctx.group(p + "_pick"):
                ctx.constraint(name=p + "_pick", expr=tool, target=grasp, K=K, **LAW)
                ctx.monitor(name=p + "_pick", expr=frame_error(tool, grasp), lower=TOL_FINE,
                            argument=p + ".pick.done")
        with ctx.group(p + "_lift"):
            start = vector(*[ctx.latch(c(origin(F[p]))) for c in (coord_x, coord_y, coord_z)])
            goal = start + removal * d["standoff"]
            ctx.constraint(name=p + "_lift", expr=origin(F[p]), target=goal, K=K, **LAW)
            ctx.monitor(name=p + "_lift", expr=norm(origin(F[p]) - goal), lower=TOL_COARSE,
                        argument=p + ".lift.done")
        with ctx.group(p + "_approach"):
            ctx.constraint(name=p + "_approach", expr=F[p], target=approach, K=K, **LAW)
            ctx.monitor(name=p + "_approach", expr=frame_error(F[p], approach), lower=TOL_COARSE,
                        argument=p + ".approach.done")
        with ctx.group(p + "_lineup"):
            ctx.constraint(name=p + "_lineup", expr=F[p], target=lineup, K=K, **LAW)
            ctx.monitor(name=p + "_lineup", expr=frame_error(F[p], lineup), lower=TOL_FINE,
                        argument=p + ".lineup.done")
        with ctx.group(p + "_insert"):
            # parts placed before this one stand at their assembled poses (not the tool, not free bodies)
            placed = {q: F[BASE] * constant(PARTS[q]["T_base_part"]) for q in list(PARTS)[:list(PARTS).index(p)]}
            MATES[p](ctx, dict(F, **placed))  # noqa: F821 (defined below)
            for k, (t, w, _value, _name) in enumerate(d["free"]):
                # a DOF no mate drives (a pin's axial position, a ring's angle): to its value at the goal pose
                err = dot(rotation(F[BASE]) * vector(*t), origin(F[p]) - origin(T_goal)) + \
                    dot(rotation(F[BASE]) * vector(*w), get_rot_vec(rotation(F[p]) * inv(rotation(T_goal))))
                ctx.constraint(name=f"{p}_free{k}", expr=err, target=0.0, K=K_INSERT, weight=W_DRIVE, priority=2,
                               **INSERT_LAW)
            done_at = F[BASE] * vector(*d["insert_goal"])
            ctx.monitor(name=p + "_insert", expr=norm(origin(F[p]) - done_at), lower=d["insert_tol"],
                        argument=p + ".insert.done")
            if MODE == "robot":
                ctx.monitor(name=p + "_force_cap", expr=norm(wrench.force), upper=FORCE_CAP,
                            argument=p + ".force_cap")
        if MODE == "robot":
            with ctx.group(p + "_retract"):
                start = vector(*[ctx.latch(c(origin(tool))) for c in (coord_x, coord_y, coord_z)])
                goal = start + removal * d["standoff"]
                ctx.constraint(name=p + "_retract", expr=origin(tool), target=goal, K=K, **LAW)
                ctx.monitor(name=p + "_retract", expr=norm(origin(tool) - goal), lower=TOL_COARSE,
                            argument=p + ".retract.done")


# The mates of each part as geometric3 constraints (entities in their component's frame).'''
"""The task file's code after PARTS: the sequence, the groups and monitors of every part (a template)."""


def _task_header(asm: Assembly, base: str, rep: str, ass: str, source: str) -> str:
    """The task file's docstring, imports and parameters, up to ``PARTS = {`` (a template)."""
    return f'''"""eTaSL task for assembly '{asm.name}', generated by cad_to_task from {source or asm.source}.

This file is meant to be read and edited. Task parameters (globals given to
load_task_file): ``mode`` "free" (each part is a free-floating body with 6
feature variables: checks without a robot) or "robot" (the part is held at
its grasp frame by URDF link ``tool_link``, default "ee"), ``gain`` (K [1/s]
of the motions; default 4 free, 40 robot), ``controller`` (law of the
motions: proportional (free default) or time_optimal (robot default), with
``vmax`` [m/s or rad/s] and ``amax`` [m/s^2 or rad/s^2]), ``insert_gain`` (K
of the mate constraints, default 10 free, 40 robot), ``insert_vmax`` / ``insert_amax``
(caps of the mates' time_optimal law while inserting, default 0.15 m/s, 2.0 m/s^2),
``force_cap`` [N] (default {FORCE_CAP_N}).

Frames: the robot base frame is the world; the camera inputs give the pose of
every component in it (``<name>_frame``). All data below are in the frame of
the reference part '{base}' (mate entities: in their own component's frame).

{rep}

Assumptions made while importing and generating:
{ass}
"""
from etasl_ros_control.expressions import (Frame, constant, coord_x, coord_y, coord_z, dot, get_rot_vec, inv,
                                           norm, origin, rot_x, rot_y, rot_z, rotation, translate, vector)
from etasl_ros_control.geometric3 import *  # noqa: F401,F403  (mate functions, ALIGNED, ANTI_ALIGNED)

ASSEMBLY = "{asm.name}"
BASE = "{base}"
# default: "robot" when the controller has joints (the ROS controller), "free" for a joint-less context
MODE = globals().get("mode") or ("robot" if getattr(globals().get("ctx"), "joint_names", None) else "free")
TOOL_LINK = globals().get("tool_link", "ee")
ROBOT = MODE == "robot"
K = float(globals().get("gain", 40.0 if ROBOT else 4.0))
CONTROLLER = globals().get("controller", "time_optimal" if ROBOT else "proportional")
VMAX = float(globals().get("vmax", 1.0))       # [m/s], [rad/s] (time_optimal)
AMAX = float(globals().get("amax", 3.0))       # [m/s^2], [rad/s^2]
K_INSERT = float(globals().get("insert_gain", 40.0 if ROBOT else 10.0))
INSERT_VMAX = float(globals().get("insert_vmax", 0.15))   # [m/s] (time_optimal) speed of the mates while inserting
INSERT_AMAX = float(globals().get("insert_amax", 2.0))    # [m/s^2]
FORCE_CAP = float(globals().get("force_cap", {FORCE_CAP_N}))   # [N]
W_DRIVE = 1.0            # weight of the mates that pull the part in (not yet satisfied at line-up)
W_GUIDE = 200.0          # weight of the mates that hold at line-up and guide the insertion (lateral, tilt)
APPROACH = {APPROACH_FACTOR}          # approach pose at APPROACH * standoff
TOL_COARSE = 5e-3        # [m] approach / lift monitors
TOL_FINE = 1e-4          # [m]; rotations count 0.1 m per rad, so 1e-3 rad
TOL_INSERT = 1e-5        # [m] (PARTS[p]["insert_tol"]: this, or wider where the report found conflicting mates)
PICK_BACKOFF = 0.05      # [m] along the tool z before grasping

# Parts in assembly order: assembled pose T_base_part (the pose where the part's mates hold,
# solved from the CAD pose: the CAD pose itself when it satisfies them, the best fit of
# conflicting mates), grasp T_part_grasp, insertion direction (base frame), standoff [m]
# (line-up distance along -insertion), insert_goal (origin where the insertion is done, base
# frame), insert_tol [m] and free: the DOFs the mates leave free, (translation [m], rotation [rad] twist in the
# base frame, goal value, name), driven to the assembled pose while inserting so every DOF ends as designed.
PARTS = {{'''


def generate_task(asm: Assembly, directions: dict[str, Direction], report: DofReport,
                  assumptions: list[str], source: str = "", goals: dict | None = None) -> str:
    """The text of the task file for ``asm``.

    ``goals`` (:func:`..analysis.goal.solve_goals`, computed when not given): the pose each part's
    insertion ends at, from its mates; line-up and approach poses are relative to it.

    Raises:
        CadImportError: a part's mates cannot be solved (see :mod:`..analysis.goal`).
    """
    goals, base, Tb_inv, R_b, order, rep, ass = _prelude(asm, report, assumptions, goals, "    ")
    from ..analysis.free_dofs import free_dofs
    free = free_dofs(asm, goals)
    lines: list[str] = []
    lines.append(_task_header(asm, base, rep, ass, source))
    tol, goal, conflicted = _goal_tables(goals, order)
    for part in order:
        comp = asm.components[part]
        direction = directions[part]
        T_base_goal = Tb_inv @ goal[part]
        pad = " " * (len(part) + 8)
        lines.append(f'''    "{part}": dict(T_base_part={_m(T_base_goal, pad + " " * (len("T_base_part=") + 4))},
    {pad}T_part_grasp={_m(comp.T_comp_grasp, pad + " " * (len("T_part_grasp=") + 4))},
    {pad}insertion={_v(R_b @ direction.insertion)}, standoff={_f(direction.standoff)},
    {pad}insert_goal={_v(T_base_goal[:3, 3])}, insert_tol={_f(tol[part])},
    {pad}free={_free_list(free.get(part, []), R_b)}),  # {direction.source}''')
    lines.append("}")
    lines.append(_TASK_BODY)
    for part in order:
        lines.append(f"def mates_{part}(ctx, F):")
        mate_indices = _mates_at_insert(asm, order, part)
        for k in mate_indices:
            lines.append(_mate_block(asm, k, part, directions[part], goals, part in conflicted))
        if not mate_indices:
            lines.append("    pass")
        lines.append("")
        lines.append("")
    lines.append("MATES = {" + ", ".join(f'"{part}": mates_{part}' for part in order) + "}")
    return "\n".join(lines) + "\n"


def _lua_frame(T: np.ndarray) -> str:
    """A 4x4 transform as a KDL value: Frame(Rotation(9 numbers row by row), Vector(x, y, z))."""
    T = np.asarray(T, dtype=float)
    return (f"Frame(Rotation({', '.join(_f(v) for v in T[:3, :3].ravel())}), "
            f"Vector({', '.join(_f(v) for v in T[:3, 3])}))")


def _lua_free(dofs: list, R_b: np.ndarray) -> str:
    """The free DOFs of a part as a Lua table: {t = translation, w = rotation (base frame), value, name}."""
    return "{" + ", ".join(f"{{t = {_lua_v(R_b @ d.twist[:3])}, w = {_lua_v(R_b @ d.twist[3:])}, "
                           f"value = {_f(d.value)}, name = {d.name!r}}}" for d in dofs) + "}"


def _lua_v(a) -> str:
    return "{" + ", ".join(_f(x) for x in np.asarray(a, dtype=float).ravel()) + "}"


_LUA_BODY = """
-- One event per phase: the sequence activates the next group when it arrives; {group, event, gripper}
function make_sequence(mode)
    local steps = {}
    local function add(g, e, grip) steps[#steps + 1] = {g, e, grip or false} end
    for _, p in ipairs(PART_ORDER) do
        if mode == "robot" then
            add(p .. "_pick_approach", p .. ".pick_approach.done")
            add(p .. "_pick", p .. ".pick.done", "close")
        end
        add(p .. "_lift", p .. ".lift.done")
        add(p .. "_approach", p .. ".approach.done")
        add(p .. "_lineup", p .. ".lineup.done")
        add(p .. "_insert", p .. ".insert.done", mode == "robot" and "open" or false)
        if mode == "robot" then add(p .. "_retract", p .. ".retract.done") end
    end
    return steps
end
SEQUENCE = make_sequence(MODE)

-- position error [m] + 0.1 m/rad * rotation error of Fa w.r.t. Fb (a monitor value)
local function frame_error(Fa, Fb)
    return norm(origin(Fa) - origin(Fb)) + 0.1 * norm(getRotVec(rotation(Fa) * inv(rotation(Fb))))
end

-- CONTROLLER added to a Constraint table, with its caps vmax, amax when it is time_optimal
local function with_law(t, vmax, amax)
    t.controller = CONTROLLER
    if CONTROLLER == "time_optimal" then
        t.max_velocity = vmax
        t.max_acceleration = amax
    end
    return t
end

-- the control law of the motions
local function law(t)
    t.context = ctx
    return with_law(t, VMAX, AMAX)
end

-- the mates drive the insertion with the same law, capped at the insertion speed
function insert_law(t)
    return with_law(t, INSERT_VMAX, INSERT_AMAX)
end

local function done_monitor(name, expr, lower, upper, event)
    Monitor{context = ctx, name = name, expr = expr, lower = lower, upper = upper, actionname = "exit",
            argument = event}
end
"""

_LUA_BUILD = """
F = {[BASE] = ctx:createInputChannelFrame(BASE .. "_frame")}
local cam, tool, wrench = {}, nil, nil
for _, p in ipairs(PART_ORDER) do cam[p] = ctx:createInputChannelFrame(p .. "_frame") end
if MODE == "free" then
    for _, p in ipairs(PART_ORDER) do
        local x = {}
        for i, c in ipairs({"x", "y", "z", "rx", "ry", "rz"}) do
            x[i] = Variable{context = ctx, name = p .. "_" .. c, vartype = "feature"}
        end
        F[p] = frame(rot_x(x[4]) * rot_y(x[5]) * rot_z(x[6]) * rotation(cam[p]),
                     origin(cam[p]) + vector(x[1], x[2], x[3]))
    end
elseif MODE == "robot" then
    local u = UrdfExpr()
    u:readFromParam("/robot_description")
    u:addTransform("tool", TOOL_LINK, "base_link")
    tool = u:getExpressions(ctx).tool
    wrench = ctx:createInputChannelWrench("netft_data")
    for _, p in ipairs(PART_ORDER) do F[p] = tool * inv(PARTS[p].T_part_grasp) end
else
    error("mode must be 'free' or 'robot', got " .. tostring(MODE))
end
for _, p in ipairs(PART_ORDER) do ctx:setOutputExpression(p .. "_pose", F[p]) end

for k, p in ipairs(PART_ORDER) do
    local d = PARTS[p]
    local T_goal = F[BASE] * d.T_base_part                        -- assembled pose (world)
    local removal = rotation(F[BASE]) * vector(-d.insertion[1], -d.insertion[2], -d.insertion[3])
    local lineup = frame(removal * d.standoff) * T_goal
    local approach = frame(removal * (APPROACH * d.standoff)) * T_goal
    if MODE == "robot" then
        local grasp = cam[p] * d.T_part_grasp
        ctx:pushGroup(p .. "_pick_approach")
        local target = grasp * frame(vector(0.0, 0.0, -PICK_BACKOFF))
        Constraint(law{name = p .. "_pick_approach", expr = tool, target = target, K = K})
        done_monitor(p .. "_pick_approach", frame_error(tool, target), TOL_COARSE, nil, p .. ".pick_approach.done")
        ctx:popGroup()
        ctx:pushGroup(p .. "_pick")
        Constraint(law{name = p .. "_pick", expr = tool, target = grasp, K = K})
        done_monitor(p .. "_pick", frame_error(tool, grasp), TOL_FINE, nil, p .. ".pick.done")
        ctx:popGroup()
    end
    ctx:pushGroup(p .. "_lift")
    local lift_goal = initial_value(time, origin(F[p])) + removal * d.standoff
    Constraint(law{name = p .. "_lift", expr = origin(F[p]), target = lift_goal, K = K})
    done_monitor(p .. "_lift", norm(origin(F[p]) - lift_goal), TOL_COARSE, nil, p .. ".lift.done")
    ctx:popGroup()
    ctx:pushGroup(p .. "_approach")
    Constraint(law{name = p .. "_approach", expr = F[p], target = approach, K = K})
    done_monitor(p .. "_approach", frame_error(F[p], approach), TOL_COARSE, nil, p .. ".approach.done")
    ctx:popGroup()
    ctx:pushGroup(p .. "_lineup")
    Constraint(law{name = p .. "_lineup", expr = F[p], target = lineup, K = K})
    done_monitor(p .. "_lineup", frame_error(F[p], lineup), TOL_FINE, nil, p .. ".lineup.done")
    ctx:popGroup()
    ctx:pushGroup(p .. "_insert")
    -- parts placed before this one stand at their assembled poses (not the tool, not free bodies)
    local Fi = {}
    for q, Fq in pairs(F) do Fi[q] = Fq end
    for j = 1, k - 1 do Fi[PART_ORDER[j]] = F[BASE] * PARTS[PART_ORDER[j]].T_base_part end
    MATES[p](Fi)
    for i, dof in ipairs(d.free) do
        -- a DOF no mate drives (a pin's axial position, a ring's angle): to its value at the goal pose
        local t = rotation(F[BASE]) * vector(dof.t[1], dof.t[2], dof.t[3])
        local w = rotation(F[BASE]) * vector(dof.w[1], dof.w[2], dof.w[3])
        local err = dot(t, origin(F[p]) - origin(T_goal)) + dot(w, getRotVec(rotation(F[p]) * inv(rotation(T_goal))))
        Constraint(insert_law{context = ctx, name = p .. "_free" .. (i - 1), expr = err, target = 0.0, K = K_INSERT,
                              weight = W_DRIVE, priority = 2})
    end
    local done_at = F[BASE] * vector(d.insert_goal[1], d.insert_goal[2], d.insert_goal[3])
    done_monitor(p .. "_insert", norm(origin(F[p]) - done_at), d.insert_tol, nil, p .. ".insert.done")
    if MODE == "robot" then
        done_monitor(p .. "_force_cap", norm(force(wrench)), nil, FORCE_CAP, p .. ".force_cap")
    end
    ctx:popGroup()
    if MODE == "robot" then
        ctx:pushGroup(p .. "_retract")
        local back = initial_value(time, origin(tool)) + removal * d.standoff
        Constraint(law{name = p .. "_retract", expr = origin(tool), target = back, K = K})
        done_monitor(p .. "_retract", norm(origin(tool) - back), TOL_COARSE, nil, p .. ".retract.done")
        ctx:popGroup()
    end
end
"""


def generate_lua_task(asm: Assembly, directions: dict[str, Direction], report: DofReport,
                      assumptions: list[str], source: str = "", goals: dict | None = None) -> str:
    """The text of the task file for ``asm`` in eTaSL Lua: the same task as :func:`generate_task`
    (groups, monitors and their events, inputs, outputs, mates, goals, ``SEQUENCE``), with eTaSL's names.

    Raises:
        CadImportError: a part's mates cannot be solved (see :mod:`..analysis.goal`).
    """
    goals, base, Tb_inv, R_b, order, rep, ass = _prelude(asm, report, assumptions, goals, "--   ")
    from ..analysis.free_dofs import free_dofs
    free = free_dofs(asm, goals)
    head = f"""-- eTaSL task for assembly '{asm.name}', generated by cad_to_task from {source or asm.source}.
--
-- This file is meant to be read and edited; it is the Lua form of the Python task cad_to_task writes
-- (same groups, monitors and events, inputs, outputs, mates). Task parameters (Lua globals given to
-- the loader): mode "free" (each part a free-floating body with 6 feature variables) or "robot" (the
-- part held at its grasp frame by URDF link tool_link, default "ee"; default when the controller has
-- joints), gain (K [1/s] of the motions; 4 free, 40 robot), controller (proportional (free) or
-- time_optimal (robot), with vmax and amax), insert_gain (K of the mates, 10 free, 40 robot), insert_vmax /
-- insert_amax (caps of the mates' time_optimal law while inserting, 0.15 m/s, 2.0 m/s^2), force_cap [N] ({FORCE_CAP_N}).
--
-- Frames: the robot base frame is the world; the camera inputs <name>_frame give every component's pose.
-- All data below are in the frame of the reference part '{base}' (mate entities: in their component's frame).
--
{rep}
--
-- Assumptions made while importing and generating:
{ass}
require("context")
require("geometric3")

ASSEMBLY = "{asm.name}"
BASE = "{base}"
MODE = mode or ((#ctx:getRobotJointNames() > 0) and "robot" or "free")
TOOL_LINK = tool_link or "ee"
ROBOT = MODE == "robot"
K = gain or (ROBOT and 40.0 or 4.0)
CONTROLLER = controller or (ROBOT and "time_optimal" or "proportional")
VMAX = vmax or 1.0       -- [m/s], [rad/s] (time_optimal)
AMAX = amax or 3.0       -- [m/s^2], [rad/s^2]
K_INSERT = insert_gain or (ROBOT and 40.0 or 10.0)
INSERT_VMAX = insert_vmax or 0.15   -- [m/s] (time_optimal) speed of the mates while inserting
INSERT_AMAX = insert_amax or 2.0    -- [m/s^2]
FORCE_CAP = force_cap or {FORCE_CAP_N}   -- [N]
W_DRIVE = 1.0            -- weight of the mates that pull the part in
W_GUIDE = 200.0          -- weight of the mates that hold at line-up and guide the insertion
APPROACH = {APPROACH_FACTOR}
TOL_COARSE = 5e-3        -- [m] approach / lift monitors
TOL_FINE = 1e-4          -- [m]; rotations count 0.1 m per rad
PICK_BACKOFF = 0.05      -- [m] along the tool z before grasping

-- Parts in assembly order: assembled pose T_base_part, grasp T_part_grasp, insertion direction (base
-- frame), standoff [m], insert_goal (origin where the insertion is done, base frame) and insert_tol [m].
PART_ORDER = {{{", ".join(f'"{n}"' for n in order)}}}
PARTS = {{"""
    out: list[str] = [head]
    tol, goal, conflicted = _goal_tables(goals, order)
    for n in order:
        c = asm.components[n]
        d = directions[n]
        out.append(f'    ["{n}"] = {{T_base_part = {_lua_frame(Tb_inv @ goal[n])},\n'
                   f'        T_part_grasp = {_lua_frame(c.T_comp_grasp)},\n'
                   f'        insertion = {_lua_v(R_b @ d.insertion)}, standoff = {_f(d.standoff)},\n'
                   f'        insert_goal = {_lua_v((Tb_inv @ goal[n])[:3, 3])}, insert_tol = {_f(tol[n])},\n'
                   f'        free = {_lua_free(free.get(n, []), R_b)}}},'
                   f'  -- {d.source}')
    out.append("}")
    out.append(_LUA_BODY)
    out.append("-- The mates of each part as geometric3 constraints (entities in their component's frame).")
    out.append("MATES = {}")
    for n in order:
        out.append(f'MATES["{n}"] = function(F)')
        for k in _mates_at_insert(asm, order, n):
            out.append(_mate_block(asm, k, n, directions[n], goals, n in conflicted, lua=True))
        out.append("end")
    out.append(_LUA_BUILD)
    return "\n".join(out)


def task_format(path: str | Path, fmt: str | None = None) -> str:
    """'lua' or 'py': ``fmt`` if given, else from the output file's suffix (``.lua`` -> lua)."""
    if fmt is not None:
        if fmt not in ("py", "lua"):
            raise ConfigError("--format", fmt, "py or lua")
        return fmt
    return "lua" if str(path).lower().endswith(".lua") else "py"


def write_task(path: str | Path, text: str) -> None:
    """Write (overwrite) the task file."""
    Path(path).write_text(text)

