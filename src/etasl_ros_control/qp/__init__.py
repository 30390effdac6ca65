"""qp subpackage."""
