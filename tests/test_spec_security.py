"""Hostile specs: external entities (XXE), entity expansion (billion laughs), network entities and
oversized documents are refused, and nothing is read or fetched while refusing them."""
from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
import textwrap
import threading

import pytest

from learner.spec import SpecError, check_spec, load_spec, parse_spec
from learner.xmlsafe import MAX_BYTES
from learner_specs import SMALL_SPEC


def with_doctype(doctype: str, entity_use: str) -> str:
    body = SMALL_SPEC.replace('<taskSpec name="toy">', f'<taskSpec name="toy"><!-- {entity_use} -->', 1)
    body = body.replace("number(/state/@score)", f"number(/state/@score){entity_use}")
    return doctype + "\n" + body


def refused(text: str) -> str:
    with pytest.raises(SpecError) as info:
        parse_spec(text, "evil.xml")
    (err,) = info.value.errors
    assert err.startswith("evil.xml:")
    return err


def test_xxe_spec_is_refused_and_the_file_is_never_opened(tmp_path):
    # The entity names a FIFO. A writer thread blocks in open() until someone opens the FIFO for
    # reading: if the parser in the child process did, the writer wakes before the child is done;
    # otherwise only the test's own reader, opened after the child exited, wakes it.
    fifo = tmp_path / "secret"
    os.mkfifo(fifo)
    spec = tmp_path / "xxe.xml"
    spec.write_text(with_doctype(f'<!DOCTYPE taskSpec [<!ENTITY xxe SYSTEM "file://{fifo}">]>', "&xxe;"))
    state = {"child_done": False, "woken_after_child": None}

    def writer():
        fd = os.open(fifo, os.O_WRONLY)
        state["woken_after_child"] = state["child_done"]
        try:
            os.write(fd, b"SECRET")
        except BrokenPipeError:
            pass
        os.close(fd)

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    code = textwrap.dedent(f"""
        from learner.spec import load_spec, SpecError
        try:
            load_spec({str(spec)!r})
        except SpecError as e:
            print(e)
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    state["child_done"] = True
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    thread.join(timeout=30)
    os.close(reader)
    assert done.returncode == 0, done.stderr
    assert "DOCTYPE is not allowed" in done.stdout and "SECRET" not in done.stdout
    assert state["woken_after_child"] is True


def test_xxe_contents_never_appear(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT")
    err = refused(with_doctype(f'<!DOCTYPE taskSpec [<!ENTITY xxe SYSTEM "file://{secret}">]>', "&xxe;"))
    assert "TOP-SECRET" not in err and "DOCTYPE is not allowed" in err
    assert all("TOP-SECRET" not in m for m in check_spec(
        with_doctype(f'<!DOCTYPE taskSpec [<!ENTITY xxe SYSTEM "file://{secret}">]>', "&xxe;"), "evil.xml"))


def test_network_entity_is_never_fetched():
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    port = server.getsockname()[1]
    try:
        refused(with_doctype(f'<!DOCTYPE taskSpec [<!ENTITY net SYSTEM "http://127.0.0.1:{port}/x">]>', "&net;"))
        refused(f'<!DOCTYPE taskSpec SYSTEM "http://127.0.0.1:{port}/spec.dtd">\n' + SMALL_SPEC)
        # a connect() would have completed in the kernel before parse returned
        readable, _, _ = select.select([server], [], [], 0)
        assert readable == []
    finally:
        server.close()


def test_billion_laughs_is_refused_unexpanded():
    lol = ['<!ENTITY lol0 "lol">'] + [f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10}">' for i in range(1, 10)]
    doctype = "<!DOCTYPE taskSpec [" + "".join(lol) + "]>"
    err = refused(with_doctype(doctype, "&lol9;"))
    # libxml2 stops the expansion itself, or the DOCTYPE is refused after parsing; never expanded
    assert "DOCTYPE is not allowed" in err or "amplification" in err
    assert "lollol" not in err


def test_oversized_spec_is_refused_before_parsing(tmp_path):
    padding = "<!-- " + "x" * (MAX_BYTES + 10) + " -->"
    err = refused(SMALL_SPEC + padding)
    assert "over the limit" in err
    path = tmp_path / "big.xml"
    path.write_text(SMALL_SPEC + padding)
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert "over the limit" in str(info.value) and str(path) in str(info.value)


def test_oversized_packet_is_refused():
    big = '<state score="1"><pigs>' + '<pig x="1" y="1"/>' * 70000 + "</pigs></state>"
    (err,) = check_spec(SMALL_SPEC, "s.xml", [("big.xml", big)])
    assert err.startswith("big.xml:1:1: ") and "over the limit" in err
