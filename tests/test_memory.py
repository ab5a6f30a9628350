"""Freed memory goes back to the operating system once browsers leave: one trim a moment after the last
of them disconnects (how much it gives back is measured by `teachpad bench speed --only classroom`)."""
from __future__ import annotations

import sys
import threading

import pytest

from app import memory
from app.server import Workstation
from viser_client import ViserTestClient


class Counting:
    def __init__(self):
        self.calls = 0
        self.done = threading.Event()

    def __call__(self):
        self.calls += 1
        self.done.set()


def test_a_burst_of_disconnects_costs_one_release():
    count = Counting()
    releaser = memory.Releaser(delay=0.2, release_fn=count)
    for _ in range(10):                      # a class leaving at once
        releaser.soon()
    assert count.done.wait(10)
    releaser.close()
    assert count.calls == 1                  # the first nine were cancelled before they could run


def test_closing_cancels_a_pending_release():
    count = Counting()
    releaser = memory.Releaser(delay=30.0, release_fn=count)
    releaser.soon()
    releaser.close()
    assert not releaser._timer and count.calls == 0


def test_the_workstation_releases_after_a_browser_leaves(tmp_path, monkeypatch):
    count = Counting()
    monkeypatch.setattr(memory, "release", count)
    monkeypatch.setattr(memory, "RELEASE_DELAY", 0.1)
    ws = Workstation(port=0, library_path=tmp_path / "library.sqlite").start()
    try:
        client = ViserTestClient(ws.port)
        client.wait_for(lambda: ws.server.get_clients(), what="the browser registered")
        assert count.calls == 0              # nothing while a browser is connected
        client.close()
        assert count.done.wait(20), "no release after the browser left"
    finally:
        ws.stop()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="malloc_trim is glibc's")
def test_release_trims_the_c_heap_on_linux():
    assert memory.release() is True
