"""Part shapes as triangle meshes (Open CASCADE's mesher): STL files for rviz markers and URDF visuals.

:func:`tessellate` meshes a part's B-rep (``BRepMesh_IncrementalMesh``,
chordal deviation :data:`LINEAR_DEFLECTION_MM`, angular
:data:`ANGULAR_DEFLECTION_RAD`) into vertices [m, part frame] and
outward-oriented triangles; :func:`write_stl` writes binary STL (metres);
:func:`write_part_meshes` writes one STL per part of an assembly read from
STEP (instances of one part share it) and returns the files by component;
:func:`assembly_urdf` makes a URDF of the assembly with these meshes as the
links' visual and collision geometry (``cad_to_task X.step --urdf FILE``).
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np

from ..model.assembly import Assembly

__all__ = ["tessellate", "write_stl", "read_stl", "write_part_meshes", "assembly_urdf", "LINEAR_DEFLECTION_MM",
           "ANGULAR_DEFLECTION_RAD"]

LINEAR_DEFLECTION_MM = 0.1       #: [mm] largest distance of the mesh from the surface
ANGULAR_DEFLECTION_RAD = 0.35    #: [rad] largest angle between neighbouring facets of a curved face


def tessellate(shape: Any, linear_mm: float = LINEAR_DEFLECTION_MM,
               angular_rad: float = ANGULAR_DEFLECTION_RAD) -> tuple[np.ndarray, np.ndarray]:
    """(vertices [n, 3] in m, triangles [m, 3] vertex indices, counter-clockwise seen from outside)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS
    BRepMesh_IncrementalMesh(shape, linear_mm, False, angular_rad, True)
    verts: list[np.ndarray] = []
    tris: list[np.ndarray] = []
    base = 0
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        face = TopoDS.Face(ex.Current())
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        ex.Next()
        if tri is None:
            continue
        trsf = loc.Transformation()
        n = tri.NbNodes()
        pts = np.empty((n, 3))
        for i in range(1, n + 1):
            p = tri.Node(i).Transformed(trsf)
            pts[i - 1] = (p.X(), p.Y(), p.Z())
        t = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            t = t[:, [0, 2, 1]]
        verts.append(pts * 1e-3)
        tris.append(t + base)
        base += n
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.vstack(verts), np.vstack(tris)


def write_stl(path: str | Path, vertices: np.ndarray, triangles: np.ndarray, name: str = "part") -> None:
    """Binary STL of the mesh (units as given: metres here)."""
    v = np.asarray(vertices, float)
    t = np.asarray(triangles, int)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    nrm = np.cross(b - a, c - a)
    ln = np.linalg.norm(nrm, axis=1, keepdims=True)
    nrm = np.divide(nrm, ln, out=np.zeros_like(nrm), where=ln > 0)
    rec = np.zeros(len(t), dtype=[("n", "<f4", 3), ("a", "<f4", 3), ("b", "<f4", 3), ("c", "<f4", 3),
                                  ("attr", "<u2")])
    rec["n"], rec["a"], rec["b"], rec["c"] = nrm, a, b, c
    with open(path, "wb") as fh:
        fh.write(name.encode()[:80].ljust(80, b" "))
        fh.write(struct.pack("<I", len(t)))
        fh.write(rec.tobytes())


def read_stl(path: str | Path) -> np.ndarray:
    """Triangles [m, 3, 3] of a binary STL file (for checks)."""
    data = Path(path).read_bytes()
    n = struct.unpack("<I", data[80:84])[0]
    rec = np.frombuffer(data[84:84 + 50 * n], dtype=[("n", "<f4", 3), ("a", "<f4", 3), ("b", "<f4", 3),
                                                     ("c", "<f4", 3), ("attr", "<u2")])
    return np.stack([rec["a"], rec["b"], rec["c"]], axis=1).astype(float)


def write_part_meshes(asm: Assembly, out_dir: str | Path) -> dict[str, Path]:
    """One STL per part of a STEP assembly in ``out_dir`` (created); {component: file} (shared by instances).

    Components without a B-rep (mate files) get no entry.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    done: dict[int, Path] = {}
    files: dict[str, Path] = {}
    for name, c in asm.components.items():
        if c.brep is None:
            continue
        key = id(c.brep.part)
        if key not in done:
            V, T = tessellate(c.brep.part.shape)
            f = out / f"{asm.name}_{c.brep.part.name}.stl"
            if f in done.values():          # two parts of one name
                f = out / f"{asm.name}_{c.brep.part.name}_{len(done)}.stl"
            write_stl(f, V, T, c.brep.part.name)
            done[key] = f
        files[name] = done[key]
    return files


def assembly_urdf(asm: Assembly, files: dict[str, Path], poses: dict[str, np.ndarray] | None = None) -> str:
    """A URDF of the assembly: the reference part as the root link, every other part a link on a fixed
    joint at its pose relative to it (``poses``: assembly-frame poses, default the CAD poses; e.g. the
    goal poses), visual and collision geometry its STL mesh (``file://``, metres), the STEP colour."""
    from xml.sax.saxutils import quoteattr

    from ...devices.peg_geometry import matrix_to_rpy
    poses = poses or {}
    base = asm.base
    Tb_inv = np.linalg.inv(poses.get(base, asm.components[base].T_asm_comp))
    out = [f'<?xml version="1.0"?>', f"<!-- {asm.name}: generated by cad_to_task from {asm.source} -->",
           f"<robot name={quoteattr(asm.name)}>"]
    for name, c in asm.components.items():
        out.append(f"  <link name={quoteattr(name)}>")
        if name in files:
            rgb = c.brep.color if c.brep is not None and c.brep.color is not None else (0.7, 0.7, 0.7)
            mesh = f'<mesh filename={quoteattr("file://" + str(Path(files[name]).resolve()))} scale="1 1 1"/>'
            out += [f"    <visual><geometry>{mesh}</geometry>",
                    f'      <material name={quoteattr(name + "_colour")}><color rgba="{rgb[0]:.4g} {rgb[1]:.4g} '
                    f'{rgb[2]:.4g} 1"/></material></visual>',
                    f"    <collision><geometry>{mesh}</geometry></collision>"]
        out.append("  </link>")
    for name, c in asm.components.items():
        if name == base:
            continue
        T = Tb_inv @ poses.get(name, c.T_asm_comp)
        r, p, y = matrix_to_rpy(T[:3, :3])
        xyz = " ".join(f"{v:.9g}" for v in T[:3, 3])
        out += [f"  <joint name={quoteattr(base + '_to_' + name)} type=\"fixed\">",
                f"    <parent link={quoteattr(base)}/><child link={quoteattr(name)}/>",
                f'    <origin xyz="{xyz}" rpy="{r:.12g} {p:.12g} {y:.12g}"/>', "  </joint>"]
    out.append("</robot>")
    return "\n".join(out) + "\n"
