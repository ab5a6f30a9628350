"""The tablet <-> robot packet link over UDP, as in the paper (`teachpad serve --udp PORT`).

One datagram carries exactly one packet of docs/protocol.md: a UTF-8 XML document (`<state>`,
`<touch>`, `<shotResult>`), no framing. Outgoing: every state packet (at the tablet's sampling rate),
touch packet and shot-result packet goes to the peer. Incoming: touch packets, which the workstation
applies to the game as a touch of their `source` (a physical robot sends `source="robot"`).

Who is heard: the link binds the address `--host` names and takes datagrams only from the peer's
address (`--udp-peer`; the sender's port is not checked, a robot may send from another socket than it
listens on); a datagram from anyone else is counted as `foreign` and dropped unread. With a key (the
workstation's token, `--udp-sign`), every datagram is signed: the packet, then `SIGNATURE_PREFIX`, the
hex HMAC-SHA256 of the packet's bytes under the key, and `-->`. That is an XML comment after the root
element, so the datagram is still one well-formed document for a peer that does not check. A datagram
without a good signature is counted as `unsigned` and dropped, and so is a replay of one already taken.

Size: one packet is one datagram of at most `MAX_DATAGRAM` = 65,507 bytes, the UDP maximum over IPv4.
A state packet is ~165 bytes per object: the heaviest real level shared with the project (TeamSerpentine
level-09, 109 objects) makes 15.7 KB, and the limit holds ~390 objects. The IP layer fragments a large
datagram (an Ethernet MTU carries ~1.5 KB): if one fragment is lost the packet is lost, as it would be
with our own split packets, and the next state packet (100 ms later) replaces it anyway; touch and
shot-result packets (< 1 KB) travel in one fragment. One packet per datagram keeps the paper's protocol
and needs no reassembly on the robot. Anything larger, not UTF-8, or refused by the packet parser is
counted and dropped; the link never raises into the server.
"""
from __future__ import annotations

import collections
import hashlib
import hmac
import socket
import threading
from dataclasses import dataclass, field, fields
from typing import Callable

from app.defaults import DEFAULT_HOST

MAX_DATAGRAM = 65_507        # bytes: 65,535 - 8 (UDP header) - 20 (IPv4 header)
SIGNATURE_PREFIX = b"\n<!--hmac-sha256:"
SIGNATURE_SUFFIX = b"-->"
REPLAY_MEMORY = 4096         # signatures of the last datagrams taken, refused if they come again


@dataclass
class LinkCounters:
    sent: int = 0
    received: int = 0
    foreign: int = 0     # from an address other than the peer's: dropped unread
    unsigned: int = 0    # no signature, a wrong one, or a replay (with a key)
    malformed: int = 0
    oversized: int = 0
    rejected: int = 0    # well-formed packets the session refused (e.g. a touch while the bird flies)
    last_error: str = ""
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def count(self, name: str, error: str = "") -> None:
        with self.lock:
            setattr(self, name, getattr(self, name) + 1)
            if error:
                self.last_error = error

    def snapshot(self) -> dict:
        """Every counter and the last error, as one consistent dict."""
        with self.lock:
            return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "lock"}


def parse_address(text: str) -> tuple[str, int]:
    """`HOST:PORT` -> (host, port), with a message naming the bad part."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--udp-peer: expected HOST:PORT, got {text!r}")
    return host.strip("[]"), int(port)


def sign(packet: bytes, key: bytes) -> bytes:
    mac = hmac.new(key, packet, hashlib.sha256).hexdigest().encode()
    return packet + SIGNATURE_PREFIX + mac + SIGNATURE_SUFFIX


def verified(datagram: bytes, key: bytes) -> tuple[bytes, bytes]:
    """(packet, signature) of a signed datagram; ValueError if it is not signed with `key`."""
    packet, sep, rest = datagram.rpartition(SIGNATURE_PREFIX)
    if not sep or not rest.endswith(SIGNATURE_SUFFIX):
        raise ValueError("not signed")
    mac = rest[:-len(SIGNATURE_SUFFIX)]
    if not hmac.compare_digest(mac, hmac.new(key, packet, hashlib.sha256).hexdigest().encode()):
        raise ValueError("bad signature")
    return packet, mac


def _address(host: str, port: int) -> tuple[int, tuple]:
    """(address family, socket address) of host:port, resolved once."""
    family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
    return family, address


class UdpLink:
    """A bound UDP socket: `send(xml)` to the peer; every valid incoming packet is handed to
    `on_packet(parsed, xml)` from the link's receiver thread. `parse(xml)` must raise `ValueError`
    for a bad packet (the packet parsers of web_tablet do). `key`: sign outgoing datagrams and take
    only signed incoming ones."""

    def __init__(self, port: int, peer: tuple[str, int], parse: Callable[[str], object],
                 on_packet: Callable[[object, str], None], host: str = DEFAULT_HOST, key: bytes | None = None):
        self.counters = LinkCounters()
        self._parse = parse
        self._on_packet = on_packet
        self._key = key
        self._seen: collections.OrderedDict[bytes, None] = collections.OrderedDict()
        family, bind_to = _address(host, port)
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        self._sock.bind(bind_to)
        self.address = self._sock.getsockname()
        peer_family, self.peer = _address(*peer)
        if peer_family != family:
            self._sock.close()
            raise ValueError(f"--udp-peer {peer[0]}: not reachable from --host {host} (another address family)")
        self._sock.settimeout(0.25)  # lets close() end the receiver thread promptly
        self._running = True
        self._thread = threading.Thread(target=self._receive_loop, name="udp-link", daemon=True)
        self._thread.start()

    def send(self, xml: str) -> None:
        data = xml.encode("utf-8")
        if self._key is not None:
            data = sign(data, self._key)
        if len(data) > MAX_DATAGRAM:
            self.counters.count("oversized", f"outgoing packet of {len(data)} bytes not sent")
            return
        try:
            self._sock.sendto(data, self.peer)
            self.counters.count("sent")
        except OSError as e:  # peer not listening yet (ICMP unreachable) must not stop the tablet
            self.counters.count("malformed", f"send to {self.peer[0]}:{self.peer[1]}: {e}")

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        self._sock.close()

    def _receive_loop(self) -> None:
        while self._running:
            try:
                data, sender = self._sock.recvfrom(MAX_DATAGRAM + 1)
            except socket.timeout:
                continue
            except OSError:
                if not self._running:
                    return
                continue
            self._handle(data, sender)

    def _handle(self, data: bytes, sender) -> None:
        where = f"datagram from {sender[0]}:{sender[1]}"
        if sender[0] != self.peer[0]:
            self.counters.count("foreign", f"{where}: not the peer {self.peer[0]}")
            return
        if len(data) > MAX_DATAGRAM:
            self.counters.count("oversized", f"{where}: larger than {MAX_DATAGRAM} bytes")
            return
        if self._key is not None:
            try:
                data, mac = verified(data, self._key)
            except ValueError as e:
                self.counters.count("unsigned", f"{where}: {e}")
                return
            if mac in self._seen:
                self.counters.count("unsigned", f"{where}: a replay of a datagram already taken")
                return
            self._seen[mac] = None
            while len(self._seen) > REPLAY_MEMORY:
                self._seen.popitem(last=False)
        try:
            xml = data.decode("utf-8")
            parsed = self._parse(xml)
        except (UnicodeDecodeError, ValueError) as e:
            self.counters.count("malformed", f"{where}: {e}")
            return
        self.counters.count("received")
        try:
            self._on_packet(parsed, xml)
        except ValueError as e:
            self.counters.count("rejected", f"{where}: {e}")
