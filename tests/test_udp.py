"""The UDP packet link over real sockets on loopback (127.0.0.0/8: other senders at 127.0.0.5): packets
out, touches in, datagrams from anyone but the peer and bad or unsigned ones counted and dropped while the
link keeps working; the heaviest real level's state packets whole; and the workstation's `--udp` side end
to end, its counters in the panel and the recording."""
from __future__ import annotations

import socket
import threading
import time

import pytest

from pathlib import Path

from app.udp import MAX_DATAGRAM, UdpLink, parse_address, sign, verified
from web_tablet.level import load_level
from web_tablet.packets import parse_state_packet, parse_touch_packet, touch_packet
from web_tablet.tablet import Tablet

HEAVIEST = (Path(__file__).resolve().parent.parent.parent / "shared" / "levels" / "sciencebirds"
            / "TeamSerpentine__angry-birds-level-gen-2020" / "level-09.xml")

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
])
def test_bad_datagrams_are_counted_and_dropped(link, peer, data, counter):
    peer.sendto(data, link.address)
    _wait_counter(link, counter, 1)
    assert link.counters.last_error.startswith("datagram from 127.0.0.1:")
    peer.sendto(TOUCH.encode(), link.address)   # the link still works
    link.inbox.wait(1)
    assert len(link.inbox.got) == 1


def test_an_oversized_packet_is_counted_not_sent(link, peer):
    link.send("<state>" + " " * MAX_DATAGRAM + "</state>")
    assert link.counters.oversized == 1 and link.counters.sent == 0
    link.send(TOUCH)
    assert peer.recvfrom(MAX_DATAGRAM + 1)[0] == TOUCH.encode()


@pytest.fixture
def stranger():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.5", 0))   # another address of this machine: not the peer's
    yield s
    s.close()


def test_a_datagram_from_anyone_but_the_peer_is_counted_and_dropped(link, peer, stranger):
    stranger.sendto(TOUCH.encode(), link.address)
    _wait_counter(link, "foreign", 1)
    assert "127.0.0.5" in link.counters.last_error and not link.inbox.got
    peer.sendto(TOUCH.encode(), link.address)
    link.inbox.wait(1)
    assert link.counters.received == 1 and link.counters.foreign == 1


def test_a_signed_link_takes_only_datagrams_signed_with_its_key_and_once(peer):
    inbox, key = Inbox(), b"the-token-of-this-start"
    lk = UdpLink(0, peer.getsockname(), parse_touch_packet, inbox, key=key)
    try:
        lk.send(TOUCH)
        data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
        assert verified(data, key)[0] == TOUCH.encode()
        assert parse_touch_packet(data.decode()).seq == 7   # still one well-formed XML document
        for bad in (TOUCH.encode(), sign(TOUCH.encode(), b"another key"),
                    sign(TOUCH.encode(), key).replace(b'seq="7"', b'seq="8"')):
            peer.sendto(bad, lk.address)
        _wait_counter(lk, "unsigned", 3)
        good = sign(TOUCH.encode(), key)
        peer.sendto(good, lk.address)
        inbox.wait(1)
        peer.sendto(good, lk.address)                        # a replay of what was taken
        _wait_counter(lk, "unsigned", 4)
        assert "replay" in lk.counters.last_error
        assert len(inbox.got) == 1 and inbox.got[0][1] == TOUCH
    finally:
        lk.close()


def test_the_heaviest_real_levels_state_packet_reaches_the_peer_whole(link, peer):
    if not HEAVIEST.exists():
        pytest.skip(f"the shared level files are not beside this checkout ({HEAVIEST})")
    tablet = Tablet(load_level(HEAVIEST), 0)
    state = tablet.state_packet()
    packet = parse_state_packet(state)
    assert len(packet.pigs) + len(packet.blocks) + len(packet.tnts) == 109
    assert len(state.encode()) > 8192                      # the old limit dropped it as oversized
    link.send(state)
    data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
    assert data.decode() == state and link.counters.oversized == 0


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
    assert parse_address("[::1]:9000") == ("::1", 9000)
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


def test_binds_the_host_it_is_given(peer):
    try:
        six = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        six.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback on this machine")
    try:
        lk = UdpLink(0, six.getsockname()[:2], parse_touch_packet, Inbox(), host="::1")
        try:
            assert lk.address[0] == "::1"
            lk.send(TOUCH)
            six.settimeout(5.0)
            assert six.recvfrom(MAX_DATAGRAM + 1)[0] == TOUCH.encode()
        finally:
            lk.close()
        with pytest.raises(ValueError, match="another address family"):
            UdpLink(0, ("127.0.0.1", 9), parse_touch_packet, Inbox(), host="::1")
    finally:
        six.close()


def test_workstation_sends_the_heaviest_level_and_shows_and_records_its_counters(tmp_path, peer, stranger):
    from recording.reader import read_log
    from app.server import Workstation

    if not HEAVIEST.exists():
        pytest.skip(f"the shared level files are not beside this checkout ({HEAVIEST})")
    port = _free_udp_port()
    ws = Workstation(port=0, levels=[HEAVIEST], library_path=tmp_path / "lib.sqlite", udp_port=port,
                     udp_peer=peer.getsockname(), logs_dir=tmp_path / "logs", time_scale=4.0).start()
    try:
        states = 0
        while states < 3:
            data, _ = peer.recvfrom(MAX_DATAGRAM + 1)
            if data.startswith(b"<state"):
                assert parse_state_packet(data.decode()).level == "level-09"
                states += 1
        stranger.sendto(TOUCH.encode(), ("127.0.0.1", port))
        _wait_counter(ws.udp, "foreign", 1)
        deadline = time.monotonic() + 10
        while "foreign 1" not in ws.panel.link.content:
            assert time.monotonic() < deadline, ws.panel.link.content
            time.sleep(0.02)
        assert ws.panel.link.visible and "sent " in ws.panel.link.content
        assert ws.udp.counters.oversized == 0 and ws.udp.counters.received == 0
    finally:
        ws.stop()
    recorded = [m.payload for m in read_log(ws.recorder.path).log_messages({"/link/udp"})]
    assert recorded and recorded[-1]["foreign"] == 1 and recorded[-1]["sent"] >= 3
    assert recorded[-1]["oversized"] == 0
