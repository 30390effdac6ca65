"""cad subpackage."""
