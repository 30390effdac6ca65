"""The package's Python log records on rosout (and so on the console of roslaunch).

rospy sends only its own ``rospy.log*`` calls to ``/rosout``; records of ordinary
``logging`` loggers (a controller that aborts, a task that fails to load, the joint
limits loader's warning) end up in the node's log file only, where nobody looks.
:func:`forward_to_rosout` attaches a queue handler to the ``etasl_ros_control`` logger:
the thread that logs (possibly the real-time loop, once per fault) only puts the record
on a queue; a listener thread passes it on to ``rospy.logerr`` / ``rospy.logwarn``.
"""
from __future__ import annotations

import logging
import logging.handlers
import queue

__all__ = ["forward_to_rosout", "CompileStateParam", "COMPILE_STARTED", "COMPILE_ENDED"]

COMPILE_STARTED = ("compiling task ",)                                  # qp/codegen's messages
COMPILE_ENDED = ("compiled task ", "C compilation of the task failed")


class _RospyHandler(logging.Handler):
    """Hands a record to rospy at its level (listener thread)."""

    def emit(self, record: logging.LogRecord) -> None:
        import rospy
        msg = record.getMessage()
        if record.levelno >= logging.ERROR:
            rospy.logerr(msg)
        elif record.levelno >= logging.WARNING:
            rospy.logwarn(msg)
        else:
            rospy.loginfo(msg)


def forward_to_rosout(level: int = logging.WARNING, logger: str = "etasl_ros_control"
                      ) -> logging.handlers.QueueListener:
    """Forward records of ``logger`` at ``level`` and above to rosout; returns the started listener.

    Records still reach the log file (they propagate as before).
    """
    q: queue.SimpleQueue = queue.SimpleQueue()
    qh = logging.handlers.QueueHandler(q)
    qh.setLevel(level)
    lg = logging.getLogger(logger)
    lg.addHandler(qh)
    if lg.getEffectiveLevel() > level:
        lg.setLevel(level)
    listener = logging.handlers.QueueListener(q, _RospyHandler(), respect_handler_level=False)
    listener.start()
    return listener


class CompileStateParam(logging.Handler):
    """The task compile's state as the node's private parameter ``~compiling`` (the ``compiling task ...``
    message while gcc runs, '' otherwise): a parameter, unlike the rosout line, is still there for a peg
    sequence that starts waiting after the line went out.

    Runs in the thread that compiles (the controller's load, never the real-time loop).
    """

    def __init__(self, param: str = "~compiling"):
        super().__init__(logging.WARNING)
        self.param = param

    def emit(self, record: logging.LogRecord) -> None:
        import rospy
        msg = record.getMessage()
        try:
            if msg.startswith(COMPILE_STARTED):
                rospy.set_param(self.param, msg)
            elif msg.startswith(COMPILE_ENDED):
                rospy.set_param(self.param, "")
        except Exception:  # noqa: BLE001 - a master that went away must not fail the compile
            pass
