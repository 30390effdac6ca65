"""What an assembly's mates say: DOFs per pair, goal poses, free DOFs, assembly directions and order.

``dof_analysis`` (mate -> geometric3 call, DOF report per pair), ``goal`` (goal poses solved from the
mates), ``free_dofs`` (the DOFs the mates leave free), ``directions`` and ``sweep_directions``
(insertion directions and standoffs; OCC sweeps for STEP parts), ``assembly_plan`` (liaison graph,
disassembly planning), ``pipeline`` (``import_assembly``: read, plan, analyse, goals, directions: the one
import path). Imports :mod:`..model` and :mod:`..readers`.
"""
