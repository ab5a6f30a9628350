"""The learner's threads, off the interaction path: a `fast` lane for the calls of the teaching loop
(acquire, propose, revise, record a trial; each a few milliseconds, run in order) and a `slow` lane for
long work (weight fitting, re-encoding the library after a spec change), which `learner.core.Learner`
allows beside the fast calls: a fit swaps its model in when done. A job's result comes back through the
inbox, which the session's 30 Hz loop drains, so every state change of the session still happens on
one thread at a time under the session's lock."""
from __future__ import annotations

import logging
import queue
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable

log = logging.getLogger(__name__)


class LearnerThread:
    LANES = ("fast", "slow")

    def __init__(self, name: str = "learner"):
        self._pools = {lane: ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"{name}-{lane}")
                       for lane in self.LANES}
        self.inbox: "queue.SimpleQueue[tuple[Callable, Any, BaseException | None, float]]" = queue.SimpleQueue()
        self._idle = threading.Condition()
        self._pending = 0

    def submit(self, job: Callable[[], Any], done: Callable[[Any, BaseException | None, float], None],
               lane: str = "fast") -> Future:
        """Run `job()` on a lane; later, `drain()` calls `done(result, error, finished_at)`."""
        with self._idle:
            self._pending += 1

        def run():
            try:
                result, error = job(), None
            except Exception as e:  # reported to the session, which shows it; the thread lives on
                log.debug("learner job failed", exc_info=True)  # expected ones too: an empty library
                result, error = None, e
            self.inbox.put((done, result, error, time.perf_counter()))
            with self._idle:
                self._pending -= 1
                self._idle.notify_all()
            return result

        return self._pools[lane].submit(run)

    def drain(self) -> int:
        """Deliver finished jobs' results (call from the session's loop, under its lock)."""
        n = 0
        while True:
            try:
                done, result, error, at = self.inbox.get_nowait()
            except queue.Empty:
                return n
            done(result, error, at)
            n += 1

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until no job is queued or running."""
        deadline = time.monotonic() + timeout
        with self._idle:
            while self._pending:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._idle.wait(left)
        return True

    def close(self) -> None:
        for pool in self._pools.values():
            pool.shutdown(wait=True)
