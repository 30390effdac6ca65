"""CAD import: mate files (thesis exporter, neutral YAML) and STEP assemblies to DOF reports and task files.

Subpackages by job, bottom first (a subpackage imports only itself or a lower one; docs/layers.txt,
checked by test/test_layers.py):

* :mod:`.model`: the assembly model every stage shares (``assembly``: Assembly, Component, Mate in SI
  units; ``geometry``: numeric mate geometry and the kinematic check; ``occ_shapes``: Open CASCADE basics).
* :mod:`.readers`: files to the model (``mate_readers``: the thesis exporter and the entry point
  ``read_mates``; ``neutral``; STEP: ``step_reader`` + ``inference`` + ``step_side`` -> ``step_import``;
  ``iso_fits``).
* :mod:`.analysis`: what the mates say (``dof_analysis``: mate -> geometric3, DOF per pair; ``goal``;
  ``free_dofs``; ``directions``, ``sweep_directions``; ``assembly_plan``; ``pipeline``: read + analyse,
  the one import path).
* :mod:`.generation`: files written from an analysed assembly (``task_generation``: the task file;
  ``plan_report``; ``meshing``: STL; ``step_writer``: STEP).
* :mod:`.runs`: a generated task run and judged (``sequence``: offline; ``sim_run``: the simulated cell;
  ``sim_launch``: the launch file; ``ros_sequence``: the SMACH machine; ``preview``, ``robot_scene``;
  ``placement``: the placement judge).

May import every package below it in docs/layers.txt (up to ``sequence``).
"""
