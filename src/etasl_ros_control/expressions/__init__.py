"""expressions subpackage."""
