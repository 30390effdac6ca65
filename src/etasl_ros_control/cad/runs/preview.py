"""Free-floating run of a generated task with the parts drawn in rviz (``cad_to_task preview``).

For assemblies the simulated peg cell does not know: every part is a
free-floating body (the task's "free" mode); the run starts each part
0.2 m out along its removal direction with a seeded offset and tilt (as the
tests do), plays the task's ``SEQUENCE`` in ROS time, publishes the parts as
markers (a STEP assembly's parts as their tessellated shapes, :mod:`..generation.meshing`; mate
files' parts as their box / cylinder primitives) and finally the kinematic check of every mate (1e-4 m / 1e-3 rad).

:ROS Parameters:
    ``~mates`` (str, required): mate file. ``~task_file`` (str, '' = a temporary file).
    ``~frame_id`` (str, ``base_link``), ``~origin`` (list of 3 floats [m], ``[0.5, 0, 0.1]``:
    where the reference part sits), ``~seed`` (int, 1), ``~rate_hz`` (float, 25, marker rate),
    ``~speed`` (float, 1: simulated seconds per ROS second), ``~exit_on_done`` (bool, false),
    ``~result_file`` (str, '': also write the result JSON there), ``~mesh_dir`` (str, '' = a temporary
    folder: where the STL meshes of a STEP assembly's parts are written; the markers load them from there).

:Topics: out ``~markers`` (visualization_msgs/MarkerArray), ``~result`` (std_msgs/String JSON, latched:
    completed, makespan_s, per-mate errors, ok).
"""
from __future__ import annotations

import numpy as np

__all__ = ["start_poses"]


def start_poses(asm, dirs, W: np.ndarray, seed: int, out: float = 0.2) -> dict[str, np.ndarray]:
    """Start pose (world) of every moving part: assembled pose moved ``out`` [m] along its removal
    direction, plus a seeded offset (+-0.05 m) and tilt (+-0.3 rad)."""
    from ...rotations import rpy_to_matrix
    rng = np.random.default_rng(seed)
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    res = {}
    for p in asm.moving():
        T = W @ Tb_inv @ asm.components[p].T_asm_comp
        S = T.copy()
        S[:3, 3] += W[:3, :3] @ Tb_inv[:3, :3] @ -dirs[p].insertion * out + rng.uniform(-0.05, 0.05, 3)
        S[:3, :3] = rpy_to_matrix(rng.uniform(-0.3, 0.3, 3)) @ T[:3, :3]
        res[p] = S
    return res


def _markers(asm, poses: dict[str, np.ndarray], frame_id: str, stamp, meshes: dict | None = None):
    """The parts as markers: their STEP meshes (MESH_RESOURCE, the part's colour) when ``meshes`` has them,
    else their box / cylinder primitives."""
    from geometry_msgs.msg import Point, Pose, Quaternion
    from std_msgs.msg import ColorRGBA
    from visualization_msgs.msg import Marker, MarkerArray

    from ..model.assembly import matrix_to_quat
    arr = MarkerArray()
    k = 0
    for name, comp in asm.components.items():
        T = poses.get(name)
        if T is None:
            continue
        color = ColorRGBA(0.6, 0.6, 0.65, 1.0) if comp.fixed else ColorRGBA(0.9, 0.5, 0.1, 1.0)
        if comp.brep is not None and comp.brep.color is not None:
            color = ColorRGBA(*comp.brep.color, 1.0)
        if meshes and name in meshes:
            m = Marker()
            m.header.frame_id, m.header.stamp = frame_id, stamp
            m.ns, m.id, m.action = name, k, Marker.ADD
            k += 1
            m.type = Marker.MESH_RESOURCE
            m.mesh_resource = "file://" + str(meshes[name])
            m.scale.x = m.scale.y = m.scale.z = 1.0
            m.pose = Pose(Point(*T[:3, 3]), Quaternion(*matrix_to_quat(T[:3, :3])))
            m.color = color
            arr.markers.append(m)
            continue
        for prim in comp.geometry:
            Tw = T @ prim.T_comp_prim
            m = Marker()
            m.header.frame_id, m.header.stamp = frame_id, stamp
            m.ns, m.id, m.action = name, k, Marker.ADD
            k += 1
            if prim.shape == "box":
                m.type = Marker.CUBE
                m.scale.x, m.scale.y, m.scale.z = prim.size
            else:
                m.type = Marker.CYLINDER
                m.scale.x = m.scale.y = 2 * prim.size[0]
                m.scale.z = prim.size[1]
            q = matrix_to_quat(Tw[:3, :3])
            m.pose = Pose(Point(*Tw[:3, 3]), Quaternion(*q))
            m.color = color
            arr.markers.append(m)
    return arr
