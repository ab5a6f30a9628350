"""`teachpad serve` as a user starts it: a real process, its printed URL, a client, Ctrl-C."""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading

import pytest
import websockets.exceptions

from children import ctrl_c_as_in_a_terminal
from viser_client import ViserTestClient


def _start(tmp_path, *extra):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", "0", "--no-record",
                             "--library", str(tmp_path / "lib.sqlite"), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            preexec_fn=ctrl_c_as_in_a_terminal)


def _url(proc, timeout=60.0, until=None) -> str:
    """The printed loopback URL; with `until` (a regex), also every line up to one it finds (in `proc.lines`).
    The output is read on to the end (in `proc.lines` too): a server whose pipe filled would block."""
    found, done = {}, threading.Event()
    proc.lines = []

    def read():
        for line in proc.stdout:
            proc.lines.append(line)
            m = re.search(r"workstation is at (http://127\.0\.0\.1:(\d+)\S*)", line)
            if m:
                found.setdefault("url", m.group(1))
            if "url" in found and (until is None or re.search(until, line)):
                done.set()
        done.set()

    threading.Thread(target=read, daemon=True).start()
    done.wait(timeout)
    assert "url" in found, "no URL printed"
    return found["url"]


def test_serve_prints_a_loopback_url_and_stops_on_ctrl_c(tmp_path):
    proc = _start(tmp_path)
    try:
        url = _url(proc)
        assert "token" not in url, "no token on loopback by default"
        with ViserTestClient(int(url.rsplit(":", 1)[1])) as client:
            client.gui_uuid("Darwin, your turn")
            assert client.wait_for(lambda: client.node("/tablet/screen"), what="the tablet")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


LOOPBACK = {"0100007F", "00000000000000000000000001000000"}  # 127.0.0.1 and ::1 as /proc/net writes them


def bound_addresses(kind: str, port: int) -> set[str]:
    """The local addresses of this machine's sockets on `port` (kind tcp: listening, udp: any), read
    from the kernel's socket tables, whatever the server says about itself."""
    found = set()
    for table in (f"/proc/net/{kind}", f"/proc/net/{kind}6"):
        with open(table) as f:
            for row in f.read().splitlines()[1:]:
                cells = row.split()
                address, hex_port = cells[1].split(":")
                if int(hex_port, 16) == port and (kind == "udp" or cells[3] == "0A"):
                    found.add(address)
    return found


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_listens_on_loopback_only_unless_asked(tmp_path):
    """`teachpad serve` with no --host: the web server and the UDP link are bound to 127.0.0.1 alone."""
    udp = free_udp_port()
    proc = _start(tmp_path, "--udp", str(udp))
    try:
        port = int(_url(proc).rsplit(":", 1)[1])
        assert bound_addresses("tcp", port) and bound_addresses("tcp", port) <= LOOPBACK
        assert bound_addresses("udp", udp) and bound_addresses("udp", udp) <= LOOPBACK
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()


def test_serve_on_the_network_prints_the_token_url_and_its_qr_code(tmp_path):
    proc = _start(tmp_path, "--host", "0.0.0.0")
    try:
        url = _url(proc, until="^\u2580+$")   # the QR code's last row: upper half blocks only
        m = re.fullmatch(r"http://127\.0\.0\.1:(\d+)/\?token=([\w-]{32,})", url)
        assert m, url
        port, token = int(m.group(1)), m.group(2)
        assert sum("\u2588" in line for line in proc.lines) > 10, "a QR code is drawn"
        with pytest.raises(websockets.exceptions.InvalidStatus):
            ViserTestClient(port)
        with ViserTestClient(port, token=token) as client:
            client.gui_uuid("Darwin, your turn")
        proc.send_signal(signal.SIGINT)
        try:
            assert proc.wait(timeout=90) == 0, "".join(proc.lines[-20:])  # on a machine loaded by other work
        except subprocess.TimeoutExpired:
            raise AssertionError("no exit 90 s after Ctrl-C; its last output:\n" + "".join(proc.lines[-20:]))
    finally:
        if proc.poll() is None:
            proc.kill()


def test_serve_with_no_token_on_the_network_warns(tmp_path):
    proc = _start(tmp_path, "--host", "0.0.0.0", "--no-token")
    try:
        _url(proc, until="warning")
        assert any("warning: --no-token" in line for line in proc.lines)
        assert not any("token=" in line for line in proc.lines)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)


@pytest.mark.parametrize("args, message", [
    (["--token", "short"], "--token: at least 8 characters"),
    (["--levels", "no/such/level.xml"], "--levels no/such/level.xml: no such file or folder"),
    (["-k", "0"], "-k 0: must be at least 1"),
    (["--udp", "9999", "--udp-peer", "nowhere"], "--udp-peer: expected HOST:PORT"),
])
def test_serve_refuses_bad_arguments(tmp_path, args, message):
    done = subprocess.run([sys.executable, "-m", "app", "serve", "--port", "0", "--no-record",
                           "--library", str(tmp_path / "lib.sqlite"), *args],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and message in done.stdout
    assert not (tmp_path / "lib.sqlite").exists(), "bad arguments must change nothing"


def test_a_bad_spec_file_is_refused_with_its_place(tmp_path):
    spec = tmp_path / "spec.xml"
    spec.write_text("<taskSpec name='x'>\n  <problem packet='state'>\n</taskSpec>\n")
    done = subprocess.run([sys.executable, "-m", "app", "serve", "--port", "0", "--no-record",
                           "--library", str(tmp_path / "lib.sqlite"), "--spec", str(spec)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert re.search(r"spec\.xml:\d+:\d+: ", done.stdout), done.stdout


def test_teachpad_alone_means_serve_on_the_defaults(monkeypatch):
    from app import cli, serve_cli

    seen = []
    monkeypatch.setattr(serve_cli, "serve", lambda args: seen.append(args) or 0)
    assert cli.main([]) == 0
    (args,) = seen
    assert (args.command, args.host, args.port, args.udp) == ("serve", "127.0.0.1", 8080, None)
