"""The assembly model every CAD stage shares: mate records, their numeric geometry, Open CASCADE basics.

``assembly``: :class:`~.assembly.Assembly` (components, mates, insertion directions; SI units, assembly
frame); ``geometry``: resolved mate semantics, measured values and the kinematic check of an assembly;
``occ_shapes``: a quiet Open CASCADE console and 4x4 poses as OCC placements (mm). Imports no other cad
subpackage.
"""
