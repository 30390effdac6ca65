"""launching.free_port: ports for nodes started later must not collide."""
from __future__ import annotations

import socket

import pytest

from etasl_ros_control import launching
from etasl_ros_control.exceptions import EtaslError
from etasl_ros_control.launching import PORT_RANGE, free_port


def test_ports_are_below_the_ephemeral_range_distinct_and_bindable():
    lo, hi = PORT_RANGE
    with open("/proc/sys/net/ipv4/ip_local_port_range") as fh:
        eph_lo = int(fh.read().split()[0])
    assert hi <= eph_lo          # what others bind to port 0 never lands here
    for kind in (socket.SOCK_DGRAM, socket.SOCK_STREAM):
        ports = [free_port(kind) for _ in range(50)]
        assert len(set(ports)) == 50 and all(lo <= p < hi for p in ports)
        for p in ports[:5]:
            with socket.socket(socket.AF_INET, kind) as s:
                s.bind(("127.0.0.1", p))


def test_a_taken_port_is_not_handed_out(monkeypatch):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        monkeypatch.setattr(launching, "PORT_RANGE", (port, port + 1))   # only that port
        monkeypatch.setattr(launching, "_handed_out", set())
        with pytest.raises(EtaslError, match="no free UDP port"):
            free_port(socket.SOCK_DGRAM)
    assert free_port(socket.SOCK_DGRAM) == port          # free again: handed out once
    with pytest.raises(EtaslError):
        free_port(socket.SOCK_DGRAM)


def test_a_publish_that_races_the_shutdown_is_no_fault_but_any_other_closed_topic_is(monkeypatch):
    """A node's thread or callback publishing while rospy shuts down gets ``publish() to a closed topic``
    (the console of a Ctrl-C'd launch showed it as a traceback); before shutdown it stays an error."""
    rospy = pytest.importorskip("rospy")
    from std_msgs.msg import String
    pub = rospy.Publisher("/test_launching/closed", String, queue_size=1)
    pub.unregister()                       # closed, as rospy's shutdown hooks close every topic
    with pytest.raises(rospy.ROSException):
        launching.publish_unless_shut_down(pub, String("x"))
    monkeypatch.setattr(rospy.core, "is_shutdown_requested", lambda: True)
    assert launching.publish_unless_shut_down(pub, String("x")) is False
