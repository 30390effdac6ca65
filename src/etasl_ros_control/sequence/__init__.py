"""sequence subpackage."""
