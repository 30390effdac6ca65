"""devices subpackage."""
