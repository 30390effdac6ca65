"""Task specification: context (variables, constraints, monitors, groups) and task files."""
from .context import CONTROLLERS, INF_TARGET, Constraint, Monitor, TaskContext, Variable
from .loader import load_task_file

__all__ = ["CONTROLLERS", "INF_TARGET", "Constraint", "Monitor", "TaskContext", "Variable", "load_task_file"]
