"""control/realtime.py: a thread's policy read back against what was asked for (the control node's rt_policies)."""
import os

from etasl_ros_control.control.realtime import policy_entry, read_policy


def test_sched_other_asked_for_always_holds_and_says_so():
    e = policy_entry(0, 0)
    assert e["requested"] == "SCHED_OTHER" and e["ok"] is True
    assert e["policy"] == read_policy(0)["policy"]


def test_fifo_asked_for_holds_only_when_the_kernel_reports_that_priority():
    e = policy_entry(0, 37)
    assert e["requested"] == "SCHED_FIFO 37"
    assert e["ok"] == (os.sched_getscheduler(0) == os.SCHED_FIFO and os.sched_getparam(0).sched_priority == 37)
