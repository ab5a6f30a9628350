"""The tablet <-> robot packet link over UDP, as in the paper (`teachpad serve --udp PORT`).

One datagram carries exactly one packet of docs/protocol.md: a UTF-8 XML document (`<state>`,
`<touch>`, `<shotResult>`), no framing, no other header. Outgoing: every state packet (at the tablet's
sampling rate), touch packet and shot-result packet goes to the peer. Incoming: touch packets, which
the workstation applies to the game as a touch of their `source` (a physical robot sends
`source="robot"`). A datagram larger than `MAX_DATAGRAM` bytes, not UTF-8, or refused by the packet
parser is counted and dropped; the link never raises into the server.
"""
from __future__ import annotations

import socket
import threading
from dataclasses import dataclass, field
from typing import Callable

from app.serve_cli import DEFAULT_HOST

MAX_DATAGRAM = 8192  # bytes; a state packet of a large level is about 3 KB


@dataclass
class LinkCounters:
    sent: int = 0
    received: int = 0
    malformed: int = 0
    oversized: int = 0
    rejected: int = 0  # well-formed packets the session refused (e.g. a touch while the bird flies)
    last_error: str = ""
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def count(self, name: str, error: str = "") -> None:
        with self.lock:
            setattr(self, name, getattr(self, name) + 1)
            if error:
                self.last_error = error


def parse_address(text: str) -> tuple[str, int]:
    """`HOST:PORT` -> (host, port), with a message naming the bad part."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"--udp-peer: expected HOST:PORT, got {text!r}")
    return host, int(port)


class UdpLink:
    """A bound UDP socket: `send(xml)` to the peer; every valid incoming packet is handed to
    `on_packet(parsed, xml)` from the link's receiver thread. `parse(xml)` must raise `ValueError`
    for a bad packet (the packet parsers of web_tablet do)."""

    def __init__(self, port: int, peer: tuple[str, int], parse: Callable[[str], object],
                 on_packet: Callable[[object, str], None], host: str = DEFAULT_HOST):
        self.peer = peer
        self.counters = LinkCounters()
        self._parse = parse
        self._on_packet = on_packet
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((host, port))
        self._sock.settimeout(0.25)  # lets close() end the receiver thread promptly
        self.address = self._sock.getsockname()
        self._running = True
        self._thread = threading.Thread(target=self._receive_loop, name="udp-link", daemon=True)
        self._thread.start()

    def send(self, xml: str) -> None:
        data = xml.encode("utf-8")
        if len(data) > MAX_DATAGRAM:
            self.counters.count("oversized", f"outgoing packet of {len(data)} bytes not sent")
            return
        try:
            self._sock.sendto(data, self.peer)
            self.counters.count("sent")
        except OSError as e:  # peer not listening yet (ICMP unreachable) must not stop the tablet
            self.counters.count("malformed", f"send to {self.peer}: {e}")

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
        if len(data) > MAX_DATAGRAM:
            self.counters.count("oversized", f"{where}: larger than {MAX_DATAGRAM} bytes")
            return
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
