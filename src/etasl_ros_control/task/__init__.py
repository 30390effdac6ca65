"""task subpackage."""
