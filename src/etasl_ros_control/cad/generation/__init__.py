"""Files written from an analysed assembly: the task file, the plan report, part meshes, STEP files.

``task_generation`` (the readable Python task file and its ``SEQUENCE``), ``plan_report`` (the report of
``cad_to_task --report-json``), ``meshing`` (parts as STL meshes for rviz and URDF visuals),
``step_writer`` (STEP assemblies: the shipped examples, test variants). Imports :mod:`..model`,
:mod:`..readers` and :mod:`..analysis`.
"""
