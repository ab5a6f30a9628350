"""The session's observer hook: `subscribe(callback)`; every event is delivered as
`callback(topic, payload)` from one dispatcher thread, in the order it happened, so a slow subscriber
(a recorder waiting for its disk) never stalls the 30 Hz loop or a browser's drag."""
from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Callable

log = logging.getLogger(__name__)

Subscriber = Callable[[str, dict], object]
_STOP = object()


class EventBus:
    def __init__(self):
        self._subscribers: list[Subscriber] = []
        self._queue: "queue.SimpleQueue" = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._delivered = threading.Condition()
        self._published = 0
        self._done = 0
        self._thread = threading.Thread(target=self._run, name="session-events", daemon=True)
        self._thread.start()

    def subscribe(self, callback: Subscriber) -> Callable[[], None]:
        """Add an observer; returns a function that removes it again."""
        with self._lock:
            self._subscribers.append(callback)

        def unsubscribe():
            with self._lock:
                if callback in self._subscribers:
                    self._subscribers.remove(callback)
        return unsubscribe

    def publish(self, topic: str, payload: dict) -> None:
        with self._delivered:
            self._published += 1
        self._queue.put((topic, payload))

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until every event published so far has been delivered."""
        deadline = time.monotonic() + timeout
        with self._delivered:
            target = self._published
            while self._done < target:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._delivered.wait(left)
        return True

    def close(self) -> None:
        self._queue.put(_STOP)
        self._thread.join(timeout=5.0)

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            topic, payload = item
            with self._lock:
                subscribers = list(self._subscribers)
            for callback in subscribers:
                try:
                    callback(topic, payload)
                except Exception:  # one broken observer must not silence the others or the session
                    log.exception("session subscriber failed on %s", topic)
            with self._delivered:
                self._done += 1
                self._delivered.notify_all()
