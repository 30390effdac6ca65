"""URDF forward kinematics vs PyKDL and pinocchio (independent URDF parser), to 1e-12."""
import casadi as ca
import numpy as np
import pytest

from etasl_ros_control.kinematics.urdf import UrdfRobot
from etasl_ros_control.task import TaskContext
from etasl_ros_control.exceptions import FrameNotFound

from robots import KR6_JOINTS, kr6_urdf, prismatic_urdf, ur_like_urdf

ROBOTS = [("kr6", kr6_urdf(0.105), KR6_JOINTS, "tcp"),
          ("urlike", ur_like_urdf(), [f"j{i}" for i in range(1, 7)], "tool"),
          ("prismatic", prismatic_urdf(), ["r1", "p1", "r2"], "tip")]


def fk_function(xml, joints, link):
    ctx = TaskContext(joints, robot_description=xml)
    T = ctx.robot().frame(link)
    q = ca.vertcat(*[v.sx for v in ctx.robot_variables])
    return ca.Function("fk", [q], [T.rot.sx, T.pos.sx])


def kdl_fk(xml, joints, link, q):
    import PyKDL as kdl
    from urdf_parser_py.urdf import URDF
    robot = URDF.from_xml_string(xml)
    parent = {j.child: j for j in robot.joints}
    chain_j, cur = [], link
    while cur in parent:
        chain_j.append(parent[cur])
        cur = parent[cur].parent
    chain = kdl.Chain()
    for j in reversed(chain_j):
        o = j.origin
        F = kdl.Frame(kdl.Rotation.RPY(*o.rpy), kdl.Vector(*o.xyz))
        chain.addSegment(kdl.Segment(kdl.Joint(kdl.Joint.Fixed), F))
        if j.type != "fixed":
            ax = np.array(j.axis, float)
            ax /= np.linalg.norm(ax)
            jt = kdl.Joint.TransAxis if j.type == "prismatic" else kdl.Joint.RotAxis
            chain.addSegment(kdl.Segment(kdl.Joint(j.name, kdl.Vector(0, 0, 0), kdl.Vector(*ax), jt), kdl.Frame()))
    names = [j.name for j in reversed(chain_j) if j.type != "fixed"]
    qa = kdl.JntArray(len(names))
    for i, n in enumerate(names):
        qa[i] = q[joints.index(n)]
    out = kdl.Frame()
    kdl.ChainFkSolverPos_recursive(chain).JntToCart(qa, out)
    R = np.array([[out.M[i, k] for k in range(3)] for i in range(3)])
    return R, np.array([out.p[i] for i in range(3)])


def pin_fk(xml, joints, link, q):
    import pinocchio as pin
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    qp = pin.neutral(model)
    for i, n in enumerate(joints):
        jid = model.getJointId(n)
        j = model.joints[jid]
        if j.nq == 2:  # continuous joint: (cos, sin)
            qp[j.idx_q:j.idx_q + 2] = [np.cos(q[i]), np.sin(q[i])]
        else:
            qp[j.idx_q] = q[i]
    pin.forwardKinematics(model, data, qp)
    pin.updateFramePlacements(model, data)
    M = data.oMf[model.getFrameId(link)]
    return np.array(M.rotation), np.array(M.translation)


@pytest.mark.parametrize("name,xml,joints,link", ROBOTS)
def test_fk_matches_kdl_and_pinocchio(name, xml, joints, link):
    fk = fk_function(xml, joints, link)
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(-2.5, 2.5, len(joints))
        if name == "prismatic":
            q[1] = rng.uniform(-0.2, 0.5)
        R, p = (np.array(v) for v in fk(q))
        Rk, pk = kdl_fk(xml, joints, link, q)
        Rp, pp = pin_fk(xml, joints, link, q)
        assert np.abs(R - Rk).max() < 1e-12 and np.abs(p.ravel() - pk).max() < 1e-12
        assert np.abs(R - Rp).max() < 1e-12 and np.abs(p.ravel() - pp).max() < 1e-12


def test_kr6_flange_at_zero():
    fk = fk_function(kr6_urdf(), KR6_JOINTS, "flange")
    _, p = fk(np.zeros(6))
    assert np.allclose(np.array(p).ravel(), [0.98, 0, 0.435], atol=1e-12)


def test_jacobian_matches_finite_differences():
    xml = kr6_urdf(0.105)
    ctx = TaskContext(KR6_JOINTS, robot_description=xml)
    T = ctx.robot().frame("tcp")
    q = ca.vertcat(*[v.sx for v in ctx.robot_variables])
    Jp = ca.Function("J", [q], [ca.jacobian(T.pos.sx, q)])
    f = ca.Function("p", [q], [T.pos.sx])
    q0 = np.array([0.3, -1.2, 1.1, 0.4, 0.9, -0.5])
    J = np.array(Jp(q0))
    h = 1e-6
    Jfd = np.column_stack([(np.array(f(q0 + h * e)) - np.array(f(q0 - h * e))).ravel() / (2 * h)
                           for e in np.eye(6)])
    assert np.abs(J - Jfd).max() < 1e-8


def test_unknown_link_lists_valid_frames():
    ctx = TaskContext(KR6_JOINTS, robot_description=kr6_urdf())
    with pytest.raises(FrameNotFound) as e:
        ctx.robot().frame("nope")
    assert "tool0" in str(e.value)
