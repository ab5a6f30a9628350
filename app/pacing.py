"""Stale 3D frames dropped. viser sends the scene to every browser as one stream, and whatever a slow
browser has not shown yet waits in the buffers between (the sockets, the browser's own queue): such a
browser falls seconds behind the game. So the 30 Hz loop draws the next 3D frame only when every
browser has shown the last one. After each frame that sent something, every browser is pinged (a
localStorage read, which a browser answers in order, after applying all that was sent before it);
while a ping is unanswered longer than `PACE_S`, the loop skips the 3D drawing (the game goes on, and
the next frame drawn carries the newest state), so a slow browser gets fewer, newer frames instead of
a backlog. A browser silent for `STALL_S` (a hidden tab, which applies what it was sent at once when
shown) paces no one. The round trips are the lag each browser has (`lags`)."""
from __future__ import annotations

import threading
import time
from collections import deque

PACE_S = 0.15            # a browser this far behind holds the next 3D frame back
STALL_S = 2.0            # a browser silent this long paces no one (a hidden tab)
PING_KEY = "teachpad-frame"
KEEP_LAGS = 300


class _Ping:
    """One browser's pings: a thread that reads one localStorage key when asked, timing the answer."""

    def __init__(self, client):
        self.client = client
        self.since: float | None = None         # the unanswered ping's send time
        self.lags: deque[float] = deque(maxlen=KEEP_LAGS)
        self._due = threading.Event()
        self._gone = False
        threading.Thread(target=self._run, name=f"ping-{client.client_id}", daemon=True).start()

    def request(self) -> None:
        if self.since is None:
            self.since = time.monotonic()
            self._due.set()

    def close(self) -> None:
        self._gone = True
        self._due.set()

    def _run(self) -> None:
        while True:
            self._due.wait()
            self._due.clear()
            if self._gone:
                return
            try:
                self.client.local_storage.get_item(PING_KEY, timeout=10 * STALL_S)
            except TimeoutError:
                pass                           # stalled; asked again after the next frame
            except RuntimeError:               # it disconnected (or refuses localStorage): no pacing
                return
            else:
                self.lags.append(time.monotonic() - self.since)
            finally:
                self.since = None


class Pacer:
    def __init__(self, server, pace_s: float = PACE_S, stall_s: float = STALL_S):
        self.pace_s, self.stall_s = pace_s, stall_s
        self._pings: dict[int, _Ping] = {}
        self.skipped = 0                        # frames not drawn because a browser was behind
        server.on_client_connect(self._add)
        server.on_client_disconnect(self._remove)

    def _add(self, client) -> None:
        self._pings[client.client_id] = _Ping(client)

    def _remove(self, client) -> None:
        ping = self._pings.pop(client.client_id, None)
        if ping is not None:
            ping.close()

    def behind(self) -> bool:
        """Whether a browser has not shown the last frame yet (and is not stalled)."""
        now = time.monotonic()
        late = any(p.since is not None and self.pace_s < now - p.since < self.stall_s
                   for p in list(self._pings.values()))
        self.skipped += late
        return late

    def sent(self) -> None:
        """A frame went out: ask each browser when it has shown it."""
        for ping in list(self._pings.values()):
            ping.request()

    def lags(self) -> dict[int, list[float]]:
        """Each browser's recent round trips (s): how far behind the server it was."""
        return {cid: list(p.lags) for cid, p in list(self._pings.items())}
