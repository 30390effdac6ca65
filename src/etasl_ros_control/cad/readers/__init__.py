"""CAD files to the assembly model: mate files (thesis exporter, neutral YAML/JSON) and STEP assemblies.

``mate_readers`` (``read_mates``: any supported file by its suffix; the thesis exporter's files),
``neutral`` (the project's format, reader and writer), ``step_reader`` (XCAF tree, placements, B-rep
features, mm -> m), ``inference`` (mates from contacts), ``step_side`` (the side file), ``step_import``
(STEP -> Assembly), ``iso_fits`` (ISO 286 fit names). Imports only :mod:`..model` of the cad subpackages.
"""
