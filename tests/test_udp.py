"""The UDP packet link over real sockets on 127.0.0.1: packets out, touches in, bad datagrams counted and
dropped while the link keeps working; and the workstation's `--udp` side end to end."""
from __future__ import annotations

import socket
import threading

import pytest

from app.udp import MAX_DATAGRAM, UdpLink, parse_address
from web_tablet.packets import parse_touch_packet, touch_packet

TOUCH = touch_packet(7, 1.5, "robot", "01-direct", 0, (200.0, 500.0, 0.0), (120.0, 540.0, 0.6), (30.0, 0.7))


class Inbox:
    def __init__(self):
        self.got, self.cond = [], threading.Condition()

    def __call__(self, packet, xml):
        with self.cond:
            self.got.append((packet, xml))
            self.cond.notify_all()

    def wait(self, n, timeout=5.0):
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.got) >= n, timeout), f"{len(self.got)} of {n} packets"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def peer():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(5.0)
    yield s
    s.close()


@pytest.fixture
def link(peer):
    inbox = Inbox()
    lk = UdpLink(0, peer.getsockname(), parse_touch_packet, inbox)
    lk.inbox = inbox
    yield lk
    lk.close()


def _wait_counter(link, name, value, timeout=5.0):
    import time
    deadline = time.monotonic() + timeout
    while getattr(link.counters, name) < value:
        assert time.monotonic() < deadline, f"{name} stayed {getattr(link.counters, name)}"
        time.sleep(0.005)


def test_binds_loopback_and_sends_one_packet_per_datagram(link, peer):
    assert link.address[0] == "127.0.0.1"
    link.send(TOUCH)
    data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
    assert data.decode("utf-8") == TOUCH and link.counters.sent == 1


def test_a_touch_packet_is_received(link, peer):
    peer.sendto(TOUCH.encode(), link.address)
    link.inbox.wait(1)
    packet, xml = link.inbox.got[0]
    assert packet.source == "robot" and packet.seq == 7 and xml == TOUCH


@pytest.mark.parametrize("data, counter", [
    (b"\xff\xfe not utf-8", "malformed"),
    (b"<touch seq='1'", "malformed"),                         # not well-formed XML
    (b"<state seq='1'/>", "malformed"),                       # a packet, but not a touch
    (TOUCH.replace('power="0.7"', 'power="7"').encode(), "malformed"),   # out of range
    (b"<touch>" + b" " * MAX_DATAGRAM + b"</touch>", "oversized"),
])
def test_bad_datagrams_are_counted_and_dropped(link, peer, data, counter):
    peer.sendto(data, link.address)
    _wait_counter(link, counter, 1)
    assert link.counters.last_error.startswith("datagram from 127.0.0.1:")
    peer.sendto(TOUCH.encode(), link.address)   # the link still works
    link.inbox.wait(1)
    assert len(link.inbox.got) == 1


def test_a_refused_packet_is_counted_not_raised(peer):
    def refuse(packet, xml):
        raise ValueError("touch refused by the tablet: bird-flying")

    lk = UdpLink(0, peer.getsockname(), parse_touch_packet, refuse)
    try:
        peer.sendto(TOUCH.encode(), lk.address)
        _wait_counter(lk, "rejected", 1)
        assert "bird-flying" in lk.counters.last_error
    finally:
        lk.close()


def test_parse_address():
    assert parse_address("127.0.0.1:9000") == ("127.0.0.1", 9000)
    for bad in ("9000", "host:", "host:0", "host:70000", ":12"):
        with pytest.raises(ValueError, match="HOST:PORT"):
            parse_address(bad)


def test_workstation_speaks_udp(tmp_path, peer):
    """State packets go out at the sampling rate; a robot's touch from UDP fires the bird."""
    from app.server import Workstation

    port = _free_udp_port()
    ws = Workstation(port=0, library_path=tmp_path / "lib.sqlite", udp_port=port,
                     udp_peer=peer.getsockname(), time_scale=8.0).start()
    try:
        kinds = set()
        while "state" not in kinds:
            data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
            kinds.add(data.split(b" ", 1)[0].lstrip(b"<").decode())
        screen = ws.session.tablet.screen
        start, end = screen.drag_for_launch(35.0, 0.8)
        robot_touch = touch_packet(1, 0.0, "robot", ws.session.level_name, 0, (*start, 0.0), (*end, 0.7), (35.0, 0.8))
        peer.sendto(robot_touch.encode(), ("127.0.0.1", port))
        echoed = None
        while echoed is None:
            data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
            if data.startswith(b"<touch"):
                echoed = parse_touch_packet(data.decode())
        assert echoed.source == "robot" and echoed.accepted and abs(echoed.angle - 35.0) < 1e-6
        while not data.startswith(b"<shotResult"):
            data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
        peer.sendto(b"garbage", ("127.0.0.1", port))
        _wait_counter(ws.udp, "malformed", 1)
        assert ws.udp.counters.received == 1
    finally:
        ws.stop()
