"""Write a STEP assembly (AP214, XCAF: part names, instance names, colours, face labels) with Open CASCADE.

Used by ``config/cad/make_step.py`` (the shipped example assemblies) and by
the tests (variants of them). Shapes are OCC shapes in millimetres in their
part frame; an instance places a part with ``T_asm_part`` (4x4, translation
in mm). The file is written with the session unit mm and a fixed header
timestamp (Open CASCADE may still order the colour entities differently from
run to run).
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..model.occ_shapes import quiet_occ, trsf

__all__ = ["PartSpec", "InstanceSpec", "write_step"]


@dataclasses.dataclass
class PartSpec:
    """A part: its solid in the part frame [mm], a display colour (r, g, b in 0..1) and face labels.

    ``labels`` maps a label to a predicate on a face (called with the OCC face),
    e.g. "the planar face at z = 0"; each label must select exactly one face.
    """

    name: str
    shape: object
    color: tuple[float, float, float] = (0.7, 0.7, 0.7)
    labels: dict[str, Callable[[object], bool]] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class InstanceSpec:
    """One component of the assembly: a part placed at ``T_asm_part`` (4x4, mm) under ``name``."""

    name: str
    part: str
    T_asm_part: np.ndarray


def _faces(shape) -> list:
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    out = []
    ex = TopExp_Explorer(shape, TopAbs_FACE)
    while ex.More():
        out.append(TopoDS.Face(ex.Current()))
        ex.Next()
    return out


def write_step(path: str | Path, assembly: str, parts: Sequence[PartSpec], instances: Sequence[InstanceSpec],
               schema: str = "AP214IS", unit: str = "MM") -> None:
    """Write the assembly ``assembly`` of ``instances`` of ``parts`` to ``path`` (STEP).

    Shapes are in mm; ``unit`` is the file's length unit (MM, M, INCH ...: OCC scales the numbers).

    Raises:
        ValueError: a label selects no face or several, an instance names an unknown part.
    """
    from OCP.Interface import Interface_Static
    from OCP.Quantity import Quantity_Color, Quantity_TOC_RGB
    from OCP.STEPCAFControl import STEPCAFControl_Controller, STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_ColorGen, XCAFDoc_DocumentTool
    from OCP.IFSelect import IFSelect_RetDone

    quiet_occ()
    STEPCAFControl_Controller.Init_s()
    Interface_Static.SetIVal_s("write.stepcaf.subshapes.name", 1)
    Interface_Static.SetCVal_s("write.step.schema", schema)
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    Interface_Static.SetCVal_s("write.step.unit", unit)
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    app.InitDocument(doc)
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ct = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    asm = st.NewShape()
    TDataStd_Name.Set_s(asm, TCollection_ExtendedString(assembly))
    labels = {}
    for p in parts:
        lab = st.AddShape(p.shape, False)
        TDataStd_Name.Set_s(lab, TCollection_ExtendedString(p.name))
        ct.SetColor(lab, Quantity_Color(*p.color, Quantity_TOC_RGB), XCAFDoc_ColorGen)
        faces = _faces(p.shape)
        for name, pred in p.labels.items():
            hit = [f for f in faces if pred(f)]
            if len(hit) != 1:
                raise ValueError(f"part '{p.name}': label '{name}' selects {len(hit)} faces (needs 1)")
            sub = st.AddSubShape(lab, hit[0])
            TDataStd_Name.Set_s(sub, TCollection_ExtendedString(name))
        labels[p.name] = lab
    for inst in instances:
        if inst.part not in labels:
            raise ValueError(f"instance '{inst.name}': unknown part '{inst.part}'")
        c = st.AddComponent(asm, labels[inst.part], TopLoc_Location(trsf(inst.T_asm_part)))
        TDataStd_Name.Set_s(c, TCollection_ExtendedString(inst.name))
    st.UpdateAssemblies()
    w = STEPCAFControl_Writer()
    w.SetNameMode(True)
    w.SetColorMode(True)
    if not w.Transfer(doc, STEPControl_AsIs):
        raise ValueError(f"{assembly}: OCC could not transfer the document to STEP")
    path = str(path)
    if w.Write(path) != IFSelect_RetDone:
        raise ValueError(f"{path}: OCC could not write the file")
    # a fixed timestamp: the same assembly gives the same file
    text = Path(path).read_text()
    text = re.sub(r"(FILE_NAME\('[^']*',')[^']*(')", r"\g<1>2000-01-01T00:00:00\2", text, count=1)
    Path(path).write_text(text)
